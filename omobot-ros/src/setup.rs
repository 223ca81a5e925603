//! What a ROS robot node runs on, set up from the same run configuration as `omobot patrol` and
//! `omobot-robot` ([`RunnerConfig`]: the robot's `omobot.yaml`, the camera calibration, the
//! `[hardware]` ports): the mission's settings for that robot, the start pose (the dock, else
//! home), and the simulator or the hardware backend built for it.

use omobot_core::PinholeCamera;
use omobot_drive::{Pose2, RobotConfig};
use omobot_patrol::{HardwareBackend, HardwareConfig, ImageBank, MissionConfig, RunnerConfig, RunnerError, SimBackend, SimConfig, World};

use crate::error::RosError;

/// The robot a node runs: its files read, the mission's settings derived from them.
#[derive(Debug, Clone)]
pub struct RobotSetup {
    /// The robot's `omobot.yaml`, when the configuration names one.
    pub robot: Option<RobotConfig>,
    /// The camera's calibration, when the configuration names one.
    pub camera: Option<PinholeCamera>,
    /// The mission's settings for the robot (its footprint, speed limits, clearance, the
    /// landmarks' battery thresholds, the camera calibration), as the patrol runner sets them.
    pub mission: MissionConfig,
    /// Where the robot starts, `T_map_robot`: the dock, else home, else the origin.
    pub start: Pose2,
}

impl RobotSetup {
    /// Reads the robot's files named in `config` and derives the mission's settings on `world`.
    pub fn new(config: &RunnerConfig, world: &World) -> Result<Self, RosError> {
        let robot = config.robot().map_err(RosError::setup)?;
        let camera = config.camera().map_err(RosError::setup)?;
        let mut mission = robot.as_ref().map_or_else(MissionConfig::default, MissionConfig::for_robot);
        if let Some(b) = world.landmarks.battery {
            mission.dock.battery = b;
        }
        mission.camera = camera.clone();
        let start = world.landmarks.dock.or(world.landmarks.home).map_or_else(|| Pose2::new(0.0, 0.0, 0.0), |q| q.pose());
        Ok(Self { robot, camera, mission, start })
    }

    /// The simulator of this robot (its geometry, motors, footprint, body radius, camera and
    /// LiDAR range) in `world`, its camera showing `images`, seeded with `seed`, the battery at
    /// `start_soc`.
    pub fn sim_backend(&self, world: World, images: ImageBank, seed: u64, start_soc: f64) -> Result<SimBackend, RosError> {
        if !(0.0..=1.0).contains(&start_soc) {
            return Err(RosError::invalid("start state of charge", format!("{start_soc} (0 to 1)")));
        }
        let sim = SimConfig::for_robot(seed, self.start, start_soc, self.robot.as_ref(), self.camera.as_ref(), &self.mission.safety)
            .map_err(RosError::Backend)?;
        SimBackend::new(world, images, sim).map_err(RosError::Backend)
    }

    /// The robot's boards on the ports of its `omobot.yaml` and the configuration's `[hardware]`
    /// section (the camera: the folder `camera_dir`, if set). Fails naming what is missing: the
    /// robot file, the ADC scale, or the serial port that does not open.
    pub fn hardware_backend(&self, config: &RunnerConfig) -> Result<HardwareBackend, RosError> {
        let robot = self.robot.as_ref().ok_or_else(|| RosError::setup(RunnerError::HardwareWithoutRobot))?;
        let hw = HardwareConfig::for_robot(robot, &config.hardware).map_err(RosError::setup)?;
        HardwareBackend::open(hw).map_err(RosError::Backend)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `omobot.yaml` of body radius `radius_m`, written into `dir`.
    fn robot_yaml(dir: &std::path::Path, radius_m: f64) -> std::path::PathBuf {
        let text = format!(
            "wheel_radius: .0395\nwheel_center_x: .0825\nwheel_center_y: .1185\nrobot_circular_body_radius: {radius_m}\n\
             robot_collision_clearance: .066\nrobot_max_speed_x: .14\nrobot_max_speed_y: .14\nrobot_max_speed_w: .7\n"
        );
        let path = dir.join("omobot.yaml");
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn the_simulator_takes_the_robot_config() {
        let dir = tempfile::tempdir().unwrap();
        let yaml = robot_yaml(dir.path(), 0.21);
        let config = RunnerConfig { robot_yaml: Some(yaml), ..RunnerConfig::default() };
        let world = World::builtin_home();
        let setup = RobotSetup::new(&config, &world).unwrap();
        let robot = setup.robot.clone().unwrap();
        assert_eq!(robot.body_radius_m, 0.21);
        assert_eq!(setup.mission.safety.body_radius_m, 0.21);
        assert_eq!(setup.start, world.landmarks.dock.unwrap().pose());
        let photo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg");
        let sim = setup.sim_backend(world, ImageBank { upright: vec![photo], fallen: Vec::new() }, 1, 0.9).unwrap();
        assert_eq!(sim.true_pose(), setup.start);
        assert!(setup.sim_backend(World::builtin_home(), ImageBank::default(), 1, 1.5).is_err());
    }

    #[test]
    fn hardware_needs_the_robot_file_and_names_the_port_that_does_not_open() {
        let world = World::builtin_home();
        let none = RobotSetup::new(&RunnerConfig::default(), &world).unwrap();
        let e = none.hardware_backend(&RunnerConfig::default()).unwrap_err();
        assert!(omobot_alert::error_chain(&e).contains("robot_yaml"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let toml = dir.path().join("robot.toml");
        let example = robot_yaml(dir.path(), 0.2);
        std::fs::write(
            &toml,
            format!(
                "backend = \"hardware\"\nrobot_yaml = {:?}\n[hardware]\nmotor_port = \"/dev/omobot-missing-motor\"\nvolts_per_count = 0.0125\n",
                example.display().to_string()
            ),
        )
        .unwrap();
        let config = RunnerConfig::load(&toml).unwrap();
        let setup = RobotSetup::new(&config, &world).unwrap();
        let e = setup.hardware_backend(&config).unwrap_err();
        let chain = omobot_alert::error_chain(&e);
        assert!(chain.contains("/dev/omobot-missing-motor"), "{chain}");
        let without_scale = RunnerConfig { hardware: Default::default(), ..config };
        let e = setup.hardware_backend(&without_scale).unwrap_err();
        assert!(omobot_alert::error_chain(&e).contains("volts_per_count"), "{e}");
    }
}
