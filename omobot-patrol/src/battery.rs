//! A battery model for the simulator: charge in mAh, a draw that depends on whether the base is
//! driving, charging on the dock, and a 3-cell Li-ion open-circuit voltage curve.
//!
//! The paper reports 1 h 33 min of driving from 90 % to 30 % of a 5200 mAh pack: 3120 mAh in
//! 1.55 h, 2013 mA on average, which is the driving draw here. The idle draw (computer, LiDAR,
//! camera with the wheels stopped) is not in the paper; 900 mA is assumed. The voltage curve puts
//! 30 % at 11.3 V and 35 % at 11.4 V, so the robot code's thresholds (dock below 11.3 V, resume
//! above 11.4 V) bracket the paper's 30 % floor.

use serde::{Deserialize, Serialize};

/// Battery parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BatteryConfig {
    /// Capacity, mAh.
    pub capacity_mah: f64,
    /// Draw while driving, mA.
    pub drive_current_ma: f64,
    /// Draw while standing still, mA.
    pub idle_current_ma: f64,
    /// Charging current on the dock, mA.
    pub charge_current_ma: f64,
}

impl Default for BatteryConfig {
    fn default() -> Self {
        Self { capacity_mah: 5200.0, drive_current_ma: 3120.0 / 1.55, idle_current_ma: 900.0, charge_current_ma: 2000.0 }
    }
}

/// Open-circuit voltage by state of charge (piecewise linear).
const OCV: [(f64, f64); 7] = [(0.0, 10.5), (0.1, 11.0), (0.3, 11.3), (0.35, 11.4), (0.6, 11.8), (0.9, 12.3), (1.0, 12.55)];

/// The simulated battery.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Battery {
    /// Parameters.
    pub config: BatteryConfig,
    /// State of charge, 0..1.
    pub soc: f64,
}

impl Battery {
    /// A battery at a state of charge.
    pub fn new(config: BatteryConfig, soc: f64) -> Self {
        Self { config, soc: soc.clamp(0.0, 1.0) }
    }

    /// Terminal voltage, volts.
    ///
    /// ```
    /// use omobot_patrol::{Battery, BatteryConfig};
    /// assert!((Battery::new(BatteryConfig::default(), 0.30).voltage_v() - 11.3).abs() < 1e-9);
    /// ```
    pub fn voltage_v(&self) -> f64 {
        let s = self.soc;
        for w in OCV.windows(2) {
            if s <= w[1].0 {
                let t = (s - w[0].0) / (w[1].0 - w[0].0);
                return w[0].1 + t * (w[1].1 - w[0].1);
            }
        }
        OCV[OCV.len() - 1].1
    }

    /// Advances by `dt_s`: discharging while driving or idle, charging on the dock.
    pub fn step(&mut self, dt_s: f64, driving: bool, on_dock: bool) {
        let ma = if on_dock {
            -self.config.charge_current_ma
        } else if driving {
            self.config.drive_current_ma
        } else {
            self.config.idle_current_ma
        };
        self.soc = (self.soc - ma * dt_s / 3600.0 / self.config.capacity_mah).clamp(0.0, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_driving_endurance() {
        let mut b = Battery::new(BatteryConfig::default(), 0.9);
        let mut t = 0.0f64;
        while b.soc > 0.3 {
            b.step(1.0, true, false);
            t += 1.0;
        }
        assert!((t - 93.0 * 60.0).abs() < 2.0, "{t} s");
        assert!(b.voltage_v() <= 11.3 + 1e-9);
        b.step(600.0, false, true);
        assert!(b.voltage_v() > 11.4);
    }
}
