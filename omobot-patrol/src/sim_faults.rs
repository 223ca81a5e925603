//! Faults the simulator injects, for soaks: each kind starts at random (a Poisson process in
//! simulated time, at a rate per simulated minute) and lasts a random while. LiDAR dropouts and
//! garbage scans, encoder line noise (lost and corrupted odometry), a silent motor board (steps
//! fail as a real board's timeout does), a camera that returns nothing, battery sag (the voltage
//! reading drops), and a person who gets up, falls or walks elsewhere. Seeded: the same seed gives
//! the same faults at the same times.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How often each fault starts, per simulated minute (0 turns a kind off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultRates {
    /// The LiDAR returns no scan for 0.5–3 s.
    pub lidar_dropout_per_min: f64,
    /// One scan of garbage ranges (NaN, negative, zero, huge, random).
    pub lidar_garbage_per_min: f64,
    /// 0.2–1 s of encoder line noise: half the odometry frames lost or (one in five) corrupted.
    pub encoder_noise_per_min: f64,
    /// The motor board stops answering for 1–5 s.
    pub motor_silent_per_min: f64,
    /// The camera returns nothing for 2–10 s.
    pub camera_blank_per_min: f64,
    /// The battery reading sags by 0.5–1.5 V for 2–20 s.
    pub battery_sag_per_min: f64,
    /// The person moves to another free spot (and may get up or fall).
    pub person_moves_per_min: f64,
}

impl FaultRates {
    /// No faults.
    pub const NONE: Self = Self {
        lidar_dropout_per_min: 0.0,
        lidar_garbage_per_min: 0.0,
        encoder_noise_per_min: 0.0,
        motor_silent_per_min: 0.0,
        camera_blank_per_min: 0.0,
        battery_sag_per_min: 0.0,
        person_moves_per_min: 0.0,
    };

    /// The soak's mix: every kind, each about once every one to four simulated minutes.
    pub fn soak() -> Self {
        Self {
            lidar_dropout_per_min: 1.0,
            lidar_garbage_per_min: 1.0,
            encoder_noise_per_min: 1.0,
            motor_silent_per_min: 0.25,
            camera_blank_per_min: 0.5,
            battery_sag_per_min: 0.25,
            person_moves_per_min: 0.5,
        }
    }

    fn all(&self) -> [f64; 7] {
        [
            self.lidar_dropout_per_min,
            self.lidar_garbage_per_min,
            self.encoder_noise_per_min,
            self.motor_silent_per_min,
            self.camera_blank_per_min,
            self.battery_sag_per_min,
            self.person_moves_per_min,
        ]
    }

    /// Checks that every rate is finite, non-negative and at most 60 per minute.
    pub fn validate(&self) -> Result<(), &'static str> {
        if self.all().iter().all(|r| r.is_finite() && (0.0..=60.0).contains(r)) {
            Ok(())
        } else {
            Err("fault rates must be in [0, 60] per simulated minute")
        }
    }
}

/// The kinds of fault, as counted in [`FaultCounts`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FaultKind {
    LidarDropout,
    LidarGarbage,
    EncoderNoise,
    MotorSilent,
    CameraBlank,
    BatterySag,
    PersonMoves,
}

const KINDS: [FaultKind; 7] = [
    FaultKind::LidarDropout,
    FaultKind::LidarGarbage,
    FaultKind::EncoderNoise,
    FaultKind::MotorSilent,
    FaultKind::CameraBlank,
    FaultKind::BatterySag,
    FaultKind::PersonMoves,
];

/// How many faults of each kind were injected.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultCounts {
    /// LiDAR dropouts.
    pub lidar_dropouts: usize,
    /// Garbage scans.
    pub lidar_garbage: usize,
    /// Encoder noise bursts.
    pub encoder_noise: usize,
    /// Silent motor board periods.
    pub motor_silent: usize,
    /// Blank camera periods.
    pub camera_blank: usize,
    /// Battery sags.
    pub battery_sags: usize,
    /// Person moves.
    pub person_moves: usize,
}

impl FaultCounts {
    /// All faults injected.
    pub fn total(&self) -> usize {
        self.lidar_dropouts
            + self.lidar_garbage
            + self.encoder_noise
            + self.motor_silent
            + self.camera_blank
            + self.battery_sags
            + self.person_moves
    }
}

/// The faults active now, advanced step by step.
#[derive(Debug, Clone)]
pub(crate) struct Faults {
    rates: FaultRates,
    rng: ChaCha8Rng,
    lidar_dropout_until_s: f64,
    lidar_garbage_pending: bool,
    encoder_noise_until_s: f64,
    motor_silent_until_s: f64,
    camera_blank_until_s: f64,
    sag: (f64, f64),
    person_move_pending: bool,
    pub(crate) counts: FaultCounts,
}

impl Faults {
    pub(crate) fn new(rates: FaultRates, seed: u64) -> Self {
        Self {
            rates,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_fa17),
            lidar_dropout_until_s: f64::NEG_INFINITY,
            lidar_garbage_pending: false,
            encoder_noise_until_s: f64::NEG_INFINITY,
            motor_silent_until_s: f64::NEG_INFINITY,
            camera_blank_until_s: f64::NEG_INFINITY,
            sag: (f64::NEG_INFINITY, 0.0),
            person_move_pending: false,
            counts: FaultCounts::default(),
        }
    }

    /// Starts the faults that begin during the step from `t_s` to `t_s + dt_s`.
    pub(crate) fn advance(&mut self, t_s: f64, dt_s: f64) {
        for (kind, rate) in KINDS.into_iter().zip(self.rates.all()) {
            let p = (rate * dt_s / 60.0).clamp(0.0, 1.0);
            if p <= 0.0 || !self.rng.random_bool(p) {
                continue;
            }
            match kind {
                FaultKind::LidarDropout => {
                    self.lidar_dropout_until_s = t_s + self.rng.random_range(0.5..3.0);
                    self.counts.lidar_dropouts += 1;
                }
                FaultKind::LidarGarbage => {
                    self.lidar_garbage_pending = true;
                    self.counts.lidar_garbage += 1;
                }
                FaultKind::EncoderNoise => {
                    self.encoder_noise_until_s = t_s + self.rng.random_range(0.2..1.0);
                    self.counts.encoder_noise += 1;
                }
                FaultKind::MotorSilent => {
                    self.motor_silent_until_s = t_s + self.rng.random_range(1.0..5.0);
                    self.counts.motor_silent += 1;
                }
                FaultKind::CameraBlank => {
                    self.camera_blank_until_s = t_s + self.rng.random_range(2.0..10.0);
                    self.counts.camera_blank += 1;
                }
                FaultKind::BatterySag => {
                    self.sag = (t_s + self.rng.random_range(2.0..20.0), self.rng.random_range(0.5..1.5));
                    self.counts.battery_sags += 1;
                }
                FaultKind::PersonMoves => {
                    self.person_move_pending = true;
                    self.counts.person_moves += 1;
                }
            }
        }
    }

    pub(crate) fn motor_silent(&self, t_s: f64) -> bool {
        t_s < self.motor_silent_until_s
    }

    pub(crate) fn lidar_dropped(&self, t_s: f64) -> bool {
        t_s < self.lidar_dropout_until_s
    }

    /// Whether this scan is garbage (once per garbage fault).
    pub(crate) fn take_garbage_scan(&mut self) -> bool {
        std::mem::take(&mut self.lidar_garbage_pending)
    }

    pub(crate) fn camera_blank(&self, t_s: f64) -> bool {
        t_s < self.camera_blank_until_s
    }

    /// The voltage reading's sag now, volts.
    pub(crate) fn sag_v(&self, t_s: f64) -> f64 {
        if t_s < self.sag.0 { self.sag.1 } else { 0.0 }
    }

    /// Whether a person move is due (once per move fault).
    pub(crate) fn take_person_move(&mut self) -> bool {
        std::mem::take(&mut self.person_move_pending)
    }

    /// Odometry under line noise: most corrupted frames fail the board's checksum and are lost
    /// (no motion measured for that step); one in five gets through with a corrupted value.
    pub(crate) fn corrupt_odometry(&mut self, t_s: f64, twist: omobot_drive::BodyTwist) -> omobot_drive::BodyTwist {
        if t_s >= self.encoder_noise_until_s || self.rng.random_bool(0.5) {
            return twist;
        }
        if self.rng.random_bool(0.8) {
            return omobot_drive::BodyTwist { vx_m_s: 0.0, vy_m_s: 0.0, wz_rad_s: 0.0 };
        }
        omobot_drive::BodyTwist {
            vx_m_s: twist.vx_m_s + self.rng.random_range(-0.2..0.2),
            vy_m_s: twist.vy_m_s + self.rng.random_range(-0.2..0.2),
            wz_rad_s: twist.wz_rad_s + self.rng.random_range(-0.3..0.3),
        }
    }

    /// A garbage range reading.
    pub(crate) fn garbage_range(&mut self) -> f64 {
        match self.rng.random_range(0..6) {
            0 => f64::NAN,
            1 => -1.0,
            2 => 0.0,
            3 => 1e9,
            4 => f64::NEG_INFINITY,
            _ => self.rng.random_range(0.0..20.0),
        }
    }

    /// A random number in [0, 1) from the fault stream (for choosing where a person goes).
    pub(crate) fn unit(&mut self) -> f64 {
        self.rng.random_range(0.0..1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_start_at_their_rate_and_repeat_with_the_seed() {
        let run = |seed| {
            let mut f = Faults::new(FaultRates::soak(), seed);
            for k in 0..(20 * 60 * 20) {
                f.advance(f64::from(k) * 0.05, 0.05);
            }
            f.counts
        };
        let c = run(3);
        assert_eq!(c, run(3));
        // 20 simulated minutes at one LiDAR dropout a minute.
        assert!((8..=35).contains(&c.lidar_dropouts), "{c:?}");
        assert!(c.motor_silent <= 15 && c.total() > 40, "{c:?}");
        let mut none = Faults::new(FaultRates::NONE, 1);
        none.advance(0.0, 1000.0);
        assert_eq!(none.counts.total(), 0);
        assert!(FaultRates { battery_sag_per_min: -1.0, ..FaultRates::NONE }.validate().is_err());
    }
}
