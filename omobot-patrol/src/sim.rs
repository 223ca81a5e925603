//! The default backend: a seeded simulation of the Omobot base in a [`World`].
//!
//! - Drive: body twist → mecanum inverse kinematics → PWM through the identified motor models →
//!   [`omobot_drive::sim::DriveSim`] (wheel speeds follow the motor curves with a lag and noise).
//! - Odometry: the wheel speeds as the encoders report them (noise, and a small per-wheel scale
//!   error that makes dead reckoning drift), through forward kinematics.
//! - LiDAR: LD19-like, 450 beams per turn, 12 m, σ = 1 cm noise, 1 % dropped returns, ray-cast on
//!   the true layout (sphere tracing on its distance field) and on the people.
//! - Camera: 0.15 m high with the calibration's field of view; when a person is within 6 m, in
//!   the field of view and in line of sight, it returns a real photo of the right kind (upright or
//!   fallen) from an [`ImageBank`], the same photo for the same viewpoint; otherwise nothing.
//! - Battery: [`Battery`]; it charges when the robot is within 0.15 m of the dock.
//! - Collisions of the true body with the layout or a person are counted and stop the motion:
//!   the body is the footprint polygon at the true yaw (the Omobot robot's 0.30 m square; an
//!   obstacle cell collides when its centre is inside it, a person when their circle overlaps
//!   it), or, with `footprint: None`, the disc of `body_radius_m`.
//!
//! - Dock ([`DockBody`], none by default; set when a run docks with a final approach): the box of
//!   the dock's contacts and marker board at the world's dock, which the LiDAR sees and the body
//!   collides with (`dock`); the camera looks over it (it hides neither the marker nor a person).
//!   Without it the dock is only a pose, as in the seeded runs before it existed.
//!
//! - Scene ([`SceneCamera`], none by default): something else the camera sees, e.g. the dock's
//!   ArUco marker drawn by `omobot-dock` from the true pose; its frames (over the person photo
//!   when one is in view) are returned whenever it has a line of sight to the camera.
//!
//! - Faults ([`FaultRates`], off by default): LiDAR dropouts and garbage, encoder line noise, a
//!   silent motor board, a blank camera, battery sag, a person who moves — see [`crate::sim_faults`].
//!
//! Nothing sleeps: a step costs what its computation costs.

use omobot_core::{LaserScan, PinholeCamera};
use omobot_drive::sim::{DriveSim, MeasuredCurve};
use omobot_drive::{BodyTwist, MecanumGeometry, Pose2, SysIdController, WheelController, WheelMotorModels, WheelSpeeds};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::backend::{BackendError, Frame, RobotBackend};
use crate::battery::Battery;
use crate::costmap::Costmap;
use crate::dock_body::DockBody;
use crate::footprint::Footprint;
use crate::images::ImageBank;
use crate::landmarks::PersonState;
use crate::sim_faults::{FaultCounts, FaultRates, Faults};
use crate::world::World;

/// Simulator settings.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// Base geometry.
    pub geometry: MecanumGeometry,
    /// Motor models used by the controller and, as curves, by the simulated wheels.
    pub motors: WheelMotorModels,
    /// Wheel speed noise (fraction).
    pub wheel_noise: f64,
    /// Encoder scale errors per wheel (fraction), the source of odometry drift.
    pub encoder_scale_error: [f64; 4],
    /// The robot's body for collisions (`None`: the disc of `body_radius_m`).
    pub footprint: Option<Footprint>,
    /// Robot body radius for collisions without a footprint, metres.
    pub body_radius_m: f64,
    /// Camera intrinsics (their field of view matters).
    pub camera: PinholeCamera,
    /// Camera position in the robot frame (x forward), metres.
    pub camera_offset_m: f64,
    /// Largest distance at which the camera sees a person, metres.
    pub camera_range_m: f64,
    /// LiDAR beams per turn.
    pub lidar_beams: usize,
    /// LiDAR range, metres.
    pub lidar_range_m: (f64, f64),
    /// LiDAR range noise, metres.
    pub lidar_noise_m: f64,
    /// LiDAR position in the robot frame, metres.
    pub lidar_offset_m: (f64, f64),
    /// Starting pose `T_map_robot`.
    pub start: Pose2,
    /// Starting battery.
    pub battery: Battery,
    /// Faults to inject (none by default).
    pub faults: FaultRates,
    /// The dock as a physical object at the world's dock (`None`, the default: the dock is only a
    /// pose; see [`SimBackend::set_dock_body`]).
    pub dock_body: Option<DockBody>,
}

impl SimConfig {
    /// The Omobot robot: default geometry, the motor calibration of its `omobot.yaml`, 2 % wheel
    /// noise, encoder scale errors of about 1 %, a camera with the robot camera's field of view
    /// (1280×720), an LD19 of 450 beams, starting at `start` with the battery at `soc`.
    pub fn omobot(seed: u64, start: Pose2, soc: f64) -> Result<Self, BackendError> {
        Ok(Self {
            seed,
            geometry: MecanumGeometry::default(),
            motors: WheelMotorModels::omobot_published(),
            wheel_noise: 0.02,
            encoder_scale_error: [0.01, -0.008, 0.006, -0.012],
            footprint: Some(Footprint::omobot()),
            body_radius_m: omobot_drive::RobotConfig::default().body_radius_m,
            camera: PinholeCamera::from_hfov(omobot_core::OMOBOT_CAMERA_HFOV_RAD, 1280, 720).map_err(BackendError::CameraModel)?,
            camera_offset_m: 0.108,
            camera_range_m: 6.0,
            lidar_beams: 450,
            lidar_range_m: (0.02, 12.0),
            lidar_noise_m: 0.01,
            lidar_offset_m: (0.108, 0.0),
            start,
            battery: Battery::new(crate::battery::BatteryConfig::default(), soc),
            faults: FaultRates::NONE,
            dock_body: None,
        })
    }

    /// [`SimConfig::omobot`] with a robot's own parts: its geometry and motor fits (`robot`;
    /// the defaults without one), its camera, and the body the mission's safety checks (footprint
    /// or disc), so the simulated robot is the one the mission plans for.
    pub fn for_robot(
        seed: u64,
        start: Pose2,
        soc: f64,
        robot: Option<&omobot_drive::RobotConfig>,
        camera: Option<&PinholeCamera>,
        safety: &crate::safety::SafetyConfig,
    ) -> Result<Self, BackendError> {
        let mut sim = Self::omobot(seed, start, soc)?;
        if let Some(r) = robot {
            sim.geometry = r.geometry;
            sim.lidar_range_m = r.lidar_range_m;
            if let Some(m) = r.motors {
                sim.motors = m;
            }
        }
        if let Some(c) = camera {
            sim.camera = c.clone();
        }
        sim.body_radius_m = safety.body_radius_m;
        sim.footprint = safety.footprint;
        Ok(sim)
    }
}

/// Why a [`SceneCamera`] could not draw a frame.
pub type SceneError = Box<dyn std::error::Error + Send + Sync>;

/// Something the simulated camera sees besides the people (e.g. the dock's marker), drawn from the
/// true pose ([`SimBackend::set_scene`]).
pub trait SceneCamera: Send {
    /// Where the scene's object is on the map (x, y), metres: it is drawn only while the camera
    /// has a line of sight to this point through the true layout.
    fn anchor_m(&self) -> (f64, f64);
    /// The frame the camera sees from `t_map_camera` (the camera's position on the map and its
    /// heading, the robot's; its height and optics are the scene's), drawn over `behind` (the
    /// person photo in view, if any), or `None` when the object is out of view.
    fn render(&mut self, t_map_camera: &Pose2, behind: Option<&image::RgbImage>) -> Result<Option<image::RgbImage>, SceneError>;
}

/// A collision of the true body: when, where (true pose), with what, under which command.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Collision {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// True x, metres.
    pub x_m: f64,
    /// True y, metres.
    pub y_m: f64,
    /// True heading, radians.
    pub theta_rad: f64,
    /// `wall`, or the person hit (name, state, position).
    pub hit: String,
    /// The commanded twist.
    pub twist: BodyTwist,
}

/// The simulated robot and world.
pub struct SimBackend {
    world: World,
    truth_field: Costmap,
    config: SimConfig,
    drive: DriveSim,
    controller: SysIdController,
    battery: Battery,
    time_s: f64,
    rng: ChaCha8Rng,
    images: ImageBank,
    last_wheels: WheelSpeeds,
    moving: bool,
    encoder_noise: Normal<f64>,
    /// The people's body circles (x, y, r), fixed for the run.
    person_circles: Vec<(f64, f64, f64)>,
    lidar_noise: Normal<f64>,
    /// Decoded photos by file (a viewpoint shows the same photo again).
    photo_cache: std::collections::HashMap<std::path::PathBuf, image::RgbImage>,
    /// Collisions so far (each blocked step counts once).
    pub collisions: usize,
    /// The first collisions (at most 100).
    pub collision_log: Vec<Collision>,
    /// True trajectory: (t, x, y, θ), every 0.5 s.
    pub trajectory: Vec<(f64, f64, f64, f64)>,
    /// Camera frames that showed a person: (t, photo).
    pub photos_shown: Vec<(f64, String)>,
    faults: Faults,
    scene: Option<Box<dyn SceneCamera>>,
}

fn ray_circle(o: (f64, f64), d: (f64, f64), c: (f64, f64, f64)) -> Option<f64> {
    let (fx, fy) = (o.0 - c.0, o.1 - c.1);
    let b = fx * d.0 + fy * d.1;
    let cc = fx * fx + fy * fy - c.2 * c.2;
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

impl SimBackend {
    /// A simulator of `world` with photos from `images`.
    pub fn new(world: World, images: ImageBank, config: SimConfig) -> Result<Self, BackendError> {
        let curves = [0, 1, 2, 3].map(|w| MeasuredCurve::from_model(&config.motors.wheels[w]));
        let mut drive = DriveSim::from_curves(config.geometry, curves, config.wheel_noise, config.seed).ok_or(BackendError::WheelNoise)?;
        drive.pose = config.start;
        let truth_field = Costmap::new(&world.truth, 0.0, 0.0, 0.0);
        for p in &world.people {
            let photos = match p.state {
                PersonState::Fallen => &images.fallen,
                PersonState::Upright => &images.upright,
            };
            if photos.is_empty() {
                return Err(BackendError::NoPhoto { person: p.name.clone(), state: p.state });
            }
        }
        let setup = BackendError::Noise;
        Ok(Self {
            encoder_noise: Normal::new(0.0, 0.01).map_err(setup)?,
            lidar_noise: Normal::new(0.0, config.lidar_noise_m.abs()).map_err(setup)?,
            photo_cache: std::collections::HashMap::new(),
            faults: Faults::new(config.faults, config.seed),
            person_circles: world.people.iter().flat_map(|p| p.circles()).collect(),
            controller: SysIdController { models: config.motors, max_pwm: 255.0 },
            battery: config.battery,
            rng: ChaCha8Rng::seed_from_u64(config.seed.wrapping_add(1)),
            truth_field,
            drive,
            world,
            images,
            time_s: 0.0,
            last_wheels: WheelSpeeds::default(),
            moving: false,
            collisions: 0,
            collision_log: Vec::new(),
            trajectory: vec![(0.0, config.start.x_m, config.start.y_m, config.start.theta_rad)],
            photos_shown: Vec::new(),
            scene: None,
            config,
        })
    }

    /// The true pose `T_map_robot`.
    pub fn true_pose(&self) -> Pose2 {
        self.drive.pose
    }

    /// Draws `scene` into the camera's frames too (see the module docs); replaces any before.
    pub fn set_scene(&mut self, scene: Box<dyn SceneCamera>) {
        self.scene = Some(scene);
    }

    /// [`SimBackend::set_scene`] as a builder.
    pub fn with_scene(mut self, scene: Box<dyn SceneCamera>) -> Self {
        self.set_scene(scene);
        self
    }

    /// Puts the dock's box at the world's dock (`None`: removes it; nothing without a dock in the
    /// world's landmarks): the LiDAR sees it and the body collides with it from now on.
    pub fn set_dock_body(&mut self, body: Option<DockBody>) {
        self.config.dock_body = body;
    }

    /// [`SimBackend::set_dock_body`] as a builder.
    pub fn with_dock_body(mut self, body: Option<DockBody>) -> Self {
        self.set_dock_body(body);
        self
    }

    /// The dock's box, when the dock is a physical object ([`SimBackend::set_dock_body`]).
    pub fn dock_body(&self) -> Option<&DockBody> {
        self.config.dock_body.as_ref().filter(|_| self.world.landmarks.dock.is_some())
    }

    /// The dock's box and the true dock pose `T_map_dock` it stands at, when there is one.
    fn placed_dock_body(&self) -> Option<(DockBody, Pose2)> {
        self.config.dock_body.zip(self.world.landmarks.dock.map(|q| q.pose()))
    }

    /// The camera's model (its calibration or nominal field of view).
    pub fn camera(&self) -> &PinholeCamera {
        &self.config.camera
    }

    /// The camera's pose on the map (position and heading) for the robot at `pose`.
    fn camera_pose(&self, pose: &Pose2) -> Pose2 {
        let (s, c) = pose.theta_rad.sin_cos();
        Pose2::new(pose.x_m + c * self.config.camera_offset_m, pose.y_m + s * self.config.camera_offset_m, pose.theta_rad)
    }

    /// The scene's frame over `behind`, when a scene is set and in line of sight.
    fn scene_frame(&mut self, behind: Option<&image::RgbImage>) -> Result<Option<image::RgbImage>, BackendError> {
        let Some(anchor) = self.scene.as_ref().map(|s| s.anchor_m()) else { return Ok(None) };
        let cam = self.camera_pose(&self.drive.pose);
        let (dx, dy) = (anchor.0 - cam.x_m, anchor.1 - cam.y_m);
        let dist = dx.hypot(dy);
        if self.cast((cam.x_m, cam.y_m), dy.atan2(dx), dist, false) + 0.05 < dist {
            return Ok(None);
        }
        let Some(scene) = self.scene.as_mut() else { return Ok(None) };
        scene
            .render(&cam, behind)
            .map_err(|e| BackendError::Device { device: "simulated camera scene".into(), source: std::io::Error::other(e) })
    }

    /// The world simulated.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Whether the robot is on the dock now.
    pub fn on_dock_now(&self) -> bool {
        self.on_dock()
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// Puts the robot at `pose` (a person carried it there), wheels stopped.
    pub fn place(&mut self, pose: Pose2) {
        self.drive.pose = pose;
        self.drive.wheels = WheelSpeeds::default();
    }

    /// The faults injected so far.
    pub fn fault_counts(&self) -> FaultCounts {
        self.faults.counts
    }

    /// Moves the first person to a random free spot at least 1.5 m from the robot (and, when the
    /// image bank has photos of both kinds, gets them up or lets them fall three times in ten).
    fn move_person(&mut self) {
        if self.world.people.is_empty() {
            return;
        }
        let (x0, y0, x1, y1) = self.world.truth.bounds_m();
        let robot = self.drive.pose;
        for _ in 0..200 {
            let (x, y) = (x0 + (x1 - x0) * self.faults.unit(), y0 + (y1 - y0) * self.faults.unit());
            let mut person = self.world.people[0].clone();
            (person.x, person.y) = (x, y);
            if self.faults.unit() < 0.3 {
                let flipped = match person.state {
                    PersonState::Upright => PersonState::Fallen,
                    PersonState::Fallen => PersonState::Upright,
                };
                let photos = match flipped {
                    PersonState::Fallen => &self.images.fallen,
                    PersonState::Upright => &self.images.upright,
                };
                if !photos.is_empty() {
                    person.state = flipped;
                }
            }
            let circles = person.circles();
            let free = circles.iter().all(|&(cx, cy, r)| {
                self.world.truth.cell_of(cx, cy).is_some_and(|(i, j)| self.world.truth.get(i, j) == crate::map::Cell::Free)
                    && self.truth_field.distance_at(cx, cy) > r + 0.1
                    && (cx - robot.x_m).hypot(cy - robot.y_m) > 1.5
            });
            if free {
                self.world.people[0] = person;
                self.person_circles = self.world.people.iter().flat_map(|p| p.circles()).collect();
                return;
            }
        }
    }

    /// Whether the body at `p` overlaps the circle (x, y, r).
    fn touches_circle(&self, p: &Pose2, (x, y, r): (f64, f64, f64)) -> bool {
        match &self.config.footprint {
            Some(f) => f.signed_distance_at_pose_m(p.x_m, p.y_m, p.theta_rad, (x, y)) < r,
            None => (x - p.x_m).hypot(y - p.y_m) < self.config.body_radius_m + r,
        }
    }

    /// Whether the body at `p` overlaps the dock's box (when there is one).
    fn touches_dock(&self, p: &Pose2) -> bool {
        self.placed_dock_body().is_some_and(|(body, dock)| match &self.config.footprint {
            Some(f) => body.overlaps_footprint(&dock, f, p),
            None => body.overlaps_disc(&dock, (p.x_m, p.y_m), self.config.body_radius_m),
        })
    }

    fn collides(&self, p: &Pose2) -> bool {
        let wall = match &self.config.footprint {
            Some(f) => f.collides(&self.truth_field, p.x_m, p.y_m, p.theta_rad, 0.0),
            None => self.truth_field.distance_at(p.x_m, p.y_m) < self.config.body_radius_m,
        };
        wall || self.person_circles.iter().any(|&c| self.touches_circle(p, c)) || self.touches_dock(p)
    }

    /// What a colliding body at `p` touches: a person (name, state, position), the dock, else
    /// `wall`.
    fn what_is_hit(&self, p: &Pose2) -> String {
        match self.world.people.iter().find(|person| person.circles().into_iter().any(|c| self.touches_circle(p, c))) {
            Some(person) => format!("{} ({:?} at {:.2}, {:.2})", person.name, person.state, person.x, person.y),
            None if self.touches_dock(p) => "dock".to_string(),
            None => "wall".to_string(),
        }
    }

    /// Distance along a ray to the first wall, up to `max_m`; with `include_people` (the LiDAR),
    /// to the first wall, person or the dock's box.
    fn cast(&self, o: (f64, f64), angle: f64, max_m: f64, include_people: bool) -> f64 {
        let d = (angle.cos(), angle.sin());
        let mut t = 0.0;
        let res = self.world.truth.resolution_m;
        let mut hit = max_m;
        while t < max_m {
            let (x, y) = (o.0 + d.0 * t, o.1 + d.1 * t);
            let dist = self.truth_field.distance_at(x, y);
            if dist < 0.5 * res {
                hit = t;
                break;
            }
            t += (dist - 0.5 * res).max(0.25 * res);
        }
        if include_people {
            for &c in &self.person_circles {
                if let Some(tp) = ray_circle(o, d, c) {
                    hit = hit.min(tp);
                }
            }
            if let Some((body, dock)) = self.placed_dock_body()
                && let Some(tb) = body.ray_m(&dock, o, angle)
            {
                hit = hit.min(tb);
            }
        }
        hit
    }

    fn in_view(&self, pose: &Pose2) -> Option<(usize, f64)> {
        let cam = self.camera_pose(pose);
        let cam = (cam.x_m, cam.y_m);
        let half = self.config.camera.hfov_rad() / 2.0;
        let mut best: Option<(usize, f64)> = None;
        for (k, p) in self.world.people.iter().enumerate() {
            let (dx, dy) = (p.x - cam.0, p.y - cam.1);
            let dist = dx.hypot(dy);
            let bearing = omobot_core::wrap_to_pi(dy.atan2(dx) - pose.theta_rad);
            if dist > self.config.camera_range_m || bearing.abs() > half * 0.9 {
                continue;
            }
            // Line of sight to the person's centre through the true layout.
            let wall = self.cast(cam, dy.atan2(dx), dist, false);
            if wall + 0.05 < dist - 0.3 {
                continue;
            }
            if best.is_none_or(|b| dist < b.1) {
                best = Some((k, dist));
            }
        }
        best
    }
}

impl RobotBackend for SimBackend {
    fn step(&mut self, twist: &BodyTwist, dt_s: f64) -> Result<BodyTwist, BackendError> {
        self.faults.advance(self.time_s, dt_s);
        if self.faults.take_person_move() {
            self.move_person();
        }
        if self.faults.motor_silent(self.time_s) {
            // The board does not answer: the wheels coast to a stop and time passes.
            self.time_s += dt_s;
            self.drive.wheels = WheelSpeeds::default();
            self.moving = false;
            let on_dock = self.on_dock();
            self.battery.step(dt_s, false, on_dock);
            let silent = std::io::Error::new(std::io::ErrorKind::TimedOut, "no answer from the motor board (injected fault)");
            return Err(BackendError::Device { device: "motor board".into(), source: silent });
        }
        let cmd = self.controller.command(&self.config.geometry, twist);
        let before = self.drive.pose;
        let after = self.drive.step(&cmd, dt_s);
        if self.collides(&after) && !self.collides(&before) {
            self.collisions += 1;
            if self.collision_log.len() < 100 {
                let hit = self.what_is_hit(&after);
                self.collision_log.push(Collision {
                    t_s: self.time_s,
                    x_m: after.x_m,
                    y_m: after.y_m,
                    theta_rad: after.theta_rad,
                    hit,
                    twist: *twist,
                });
            }
            self.drive.pose = before;
            self.drive.wheels = WheelSpeeds::default();
        }
        self.time_s += dt_s;
        let w = self.drive.wheels.to_array();
        self.moving = w.iter().any(|v| v.abs() > 0.05);
        let on_dock = self.on_dock();
        self.battery.step(dt_s, self.moving, on_dock);
        let measured =
            WheelSpeeds::from_array([0, 1, 2, 3].map(|i| {
                w[i] * (1.0 + self.config.encoder_scale_error[i]) + self.encoder_noise.sample(&mut self.rng) * w[i].abs().min(1.0)
            }));
        let mean = WheelSpeeds::from_array([0, 1, 2, 3].map(|i| 0.5 * (measured.to_array()[i] + self.last_wheels.to_array()[i])));
        self.last_wheels = measured;
        if ((self.time_s / 0.5).floor() - ((self.time_s - dt_s) / 0.5).floor()) >= 1.0 {
            let p = self.drive.pose;
            self.trajectory.push((self.time_s, p.x_m, p.y_m, p.theta_rad));
        }
        let odometry = self.config.geometry.forward(&mean);
        Ok(self.faults.corrupt_odometry(self.time_s, odometry))
    }

    fn scan(&mut self) -> Result<Option<LaserScan>, BackendError> {
        if self.faults.lidar_dropped(self.time_s) {
            return Ok(None);
        }
        let garbage = self.faults.take_garbage_scan();
        let pose = self.drive.pose;
        let (s, c) = pose.theta_rad.sin_cos();
        let o = (
            pose.x_m + c * self.config.lidar_offset_m.0 - s * self.config.lidar_offset_m.1,
            pose.y_m + s * self.config.lidar_offset_m.0 + c * self.config.lidar_offset_m.1,
        );
        let n = self.config.lidar_beams.max(8);
        let inc = std::f64::consts::TAU / n as f64;
        let (rmin, rmax) = self.config.lidar_range_m;
        let ranges = (0..n)
            .map(|k| {
                if garbage {
                    return self.faults.garbage_range();
                }
                let a = -std::f64::consts::PI + k as f64 * inc;
                let r = self.cast(o, pose.theta_rad + a, rmax, true);
                if r >= rmax || self.rng.random_bool(0.01) { f64::INFINITY } else { (r + self.lidar_noise.sample(&mut self.rng)).max(rmin) }
            })
            .collect();
        Ok(Some(LaserScan {
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: inc,
            ranges_m: ranges,
            range_min_m: rmin,
            range_max_m: rmax,
        }))
    }

    fn battery_voltage_v(&mut self) -> Result<f64, BackendError> {
        Ok(self.battery.voltage_v() - self.faults.sag_v(self.time_s))
    }

    fn capture(&mut self) -> Result<Option<Frame>, BackendError> {
        if self.faults.camera_blank(self.time_s) {
            return Ok(None);
        }
        let pose = self.drive.pose;
        let Some((k, _)) = self.in_view(&pose) else {
            return Ok(self.scene_frame(None)?.map(|image| Frame { image, source: None }));
        };
        let person = &self.world.people[k];
        // The same photo for the same viewpoint (0.25 m cells, 45° sectors).
        let key = ((pose.x_m / 0.25).round() as i64, (pose.y_m / 0.25).round() as i64, (pose.theta_rad / 0.785).round() as i64, k);
        let path = self
            .images
            .pick(person.state, self.config.seed, key)
            .ok_or_else(|| BackendError::NoPhoto { person: person.name.clone(), state: person.state })?;
        let image = match self.photo_cache.get(&path) {
            Some(img) => img.clone(),
            None => {
                let img = omobot_vision::load_rgb(&path).map_err(BackendError::Camera)?;
                self.photo_cache.insert(path.clone(), img.clone());
                img
            }
        };
        self.photos_shown.push((self.time_s, path.display().to_string()));
        let image = self.scene_frame(Some(&image))?.unwrap_or(image);
        Ok(Some(Frame { image, source: Some(path) }))
    }

    fn on_dock(&self) -> bool {
        self.world.landmarks.dock.is_some_and(|d| (d.x - self.drive.pose.x_m).hypot(d.y - self.drive.pose.y_m) < 0.15)
    }

    fn time_s(&self) -> f64 {
        self.time_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in home without its person, the robot on the dock, noiseless LiDAR.
    fn docked(body: Option<DockBody>) -> SimBackend {
        let world = World { people: Vec::new(), ..World::builtin_home() };
        let dock = world.landmarks.dock.unwrap().pose();
        let config = SimConfig { dock_body: body, lidar_noise_m: 0.0, ..SimConfig::omobot(1, dock, 0.9).unwrap() };
        SimBackend::new(world, ImageBank { upright: vec![], fallen: vec![] }, config).unwrap()
    }

    /// The nearest return within 2° of straight ahead, metres.
    fn ahead_m(sim: &mut SimBackend) -> f64 {
        let scan = sim.scan().unwrap().unwrap();
        let k = scan.ranges_m.len() / 2;
        scan.ranges_m[k - 2..=k + 2].iter().copied().filter(|r| r.is_finite()).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_lidar_sees_the_dock_body_and_the_body_hits_it_only_when_there_is_one() {
        // Without it: the wall 0.49 m ahead of the docked LiDAR; a 10 cm drive forward is free.
        let mut plain = docked(None);
        assert!((ahead_m(&mut plain) - 0.49).abs() < 0.04, "{}", ahead_m(&mut plain));
        let fwd = BodyTwist { vx_m_s: 0.1, vy_m_s: 0.0, wz_rad_s: 0.0 };
        for _ in 0..20 {
            plain.step(&fwd, 0.05).unwrap();
        }
        assert_eq!(plain.collisions, 0);
        // With it: the contacts 0.052 m ahead, and driving into them is a collision with the dock.
        let mut sim = docked(Some(DockBody::omobot()));
        assert_eq!(sim.dock_body(), Some(&DockBody::omobot()));
        assert!((ahead_m(&mut sim) - 0.052).abs() < 1e-3, "{}", ahead_m(&mut sim));
        for _ in 0..20 {
            sim.step(&fwd, 0.05).unwrap();
        }
        assert!(sim.collisions >= 1);
        assert_eq!(sim.collision_log[0].hit, "dock");
        assert!(sim.true_pose().x_m > 0.58, "{:?}", sim.true_pose());
        // Removed again: the wall.
        sim.set_dock_body(None);
        assert!(ahead_m(&mut sim) > 0.4);
    }
}
