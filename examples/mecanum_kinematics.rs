//! Mecanum kinematics of the Omobot base: a few body twists → inverse kinematics → wheel speeds →
//! forward kinematics → the same twists back, printed with the round-trip error.
//!
//! `cargo run --example mecanum_kinematics`
#![allow(clippy::print_stdout)]

use omobot::drive::{BodyTwist, RobotConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The robot's geometry from the workspace's single source of it.
    let geometry = RobotConfig::default().geometry;
    println!(
        "wheel radius {} m, half length {} m, half width {} m (lever R = {:.4} m)",
        geometry.wheel_radius_m,
        geometry.half_length_m,
        geometry.half_width_m,
        geometry.lever_m()
    );
    let twists = [
        ("forward", BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 }),
        ("left", BodyTwist { vx_m_s: 0.0, vy_m_s: 0.1, wz_rad_s: 0.0 }),
        ("turn ccw", BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.5 }),
        ("arc", BodyTwist { vx_m_s: 0.1, vy_m_s: -0.05, wz_rad_s: 0.3 }),
    ];
    println!("{:<10}{:>30}{:>40}{:>12}", "twist", "vx, vy (m/s), ωz (rad/s)", "wheels FL FR RL RR (rad/s)", "FK error");
    let mut worst: f64 = 0.0;
    for (name, twist) in twists {
        let wheels = geometry.inverse(&twist);
        let back = geometry.forward(&wheels);
        let error = (back.vx_m_s - twist.vx_m_s).abs().max((back.vy_m_s - twist.vy_m_s).abs()).max((back.wz_rad_s - twist.wz_rad_s).abs());
        worst = worst.max(error);
        let w = wheels.to_array();
        println!(
            "{name:<10}{:>30}{:>40}{error:>12.1e}",
            format!("{:.3}, {:.3}, {:.3}", twist.vx_m_s, twist.vy_m_s, twist.wz_rad_s),
            format!("{:.3} {:.3} {:.3} {:.3}", w[0], w[1], w[2], w[3]),
        );
    }
    if worst > 1e-12 {
        return Err(format!("forward kinematics does not invert inverse kinematics (error {worst:e})").into());
    }
    println!("round trip exact to {worst:.1e}");
    Ok(())
}
