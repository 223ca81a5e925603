//! Generates the Rust types of the vendored ROS 1 message definitions (`msgs/`) with
//! roslibrust's code generator: no ROS installation is needed to build.

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    let msgs = manifest.join("msgs");
    println!("cargo:rerun-if-changed={}", msgs.display());
    let (tokens, dependent_paths) = roslibrust_codegen::find_and_generate_ros_messages_without_ros_package_path(vec![msgs])
        .map_err(|e| format!("generating ROS messages: {e}"))?;
    for path in dependent_paths {
        println!("cargo:rerun-if-changed={}", path.display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR")?).join("ros_msgs.rs");
    std::fs::write(out, tokens.to_string())?;
    Ok(())
}
