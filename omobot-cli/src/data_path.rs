//! Where the third-party reference data lives: `$OMOBOT_DATA`, else a `shared/data` folder beside the
//! current folder or the executable, or one of their ancestors (a checkout's `../shared/data`). No
//! path of the build machine is compiled in.

use std::path::PathBuf;

/// A file inside the data folder, if it exists.
pub fn data_file(relative: &str) -> Option<PathBuf> {
    let mut roots: Vec<PathBuf> = std::env::var_os("OMOBOT_DATA").map(PathBuf::from).into_iter().collect();
    if let Ok(cwd) = std::env::current_dir() {
        roots.extend(cwd.ancestors().map(|a| a.join("shared/data")));
    }
    if let Ok(exe) = std::env::current_exe() {
        roots.extend(exe.ancestors().skip(1).map(|a| a.join("shared/data")));
    }
    roots.into_iter().map(|r| r.join(relative)).find(|p| p.is_file())
}
