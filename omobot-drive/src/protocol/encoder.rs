//! The encoder board's sample line: `speed_lf,speed_rf,speed_lb,speed_rb,voltage_raw,current_ma`
//! (wheel speeds in mm/s of wheel rim, voltage as an averaged raw ADC count, current in mA).

use super::line::{LineEvent, LineSplitter};
use crate::kinematics::WheelSpeeds;

/// One encoder sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderSample {
    /// Rim speeds FL, FR, RL, RR, mm/s.
    pub wheel_speed_mm_s: [f64; 4],
    /// Battery voltage, raw averaged ADC count.
    pub voltage_raw: f64,
    /// Battery current, mA.
    pub current_ma: f64,
}

impl EncoderSample {
    /// Wheel angular speeds for a wheel radius.
    pub fn wheel_speeds(&self, wheel_radius_m: f64) -> WheelSpeeds {
        WheelSpeeds::from_array(self.wheel_speed_mm_s.map(|v| v / 1000.0 / wheel_radius_m))
    }
}

/// Errors of the encoder stream.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncoderError {
    /// A line that is not six finite numbers.
    #[error("encoder line `{0}`: expected 6 comma-separated finite numbers")]
    BadLine(String),
    /// Bytes that never formed a line.
    #[error("encoder stream: dropped {bytes} bytes ({reason})")]
    Dropped {
        /// How many bytes.
        bytes: usize,
        /// Why.
        reason: &'static str,
    },
}

/// Decodes one line.
pub fn decode_line(line: &str) -> Result<EncoderSample, EncoderError> {
    let bad = || EncoderError::BadLine(line.chars().take(120).collect());
    let vals: Vec<f64> = line.split(',').map(|f| f.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
    if vals.len() != 6 || vals.iter().any(|v| !v.is_finite()) {
        return Err(bad());
    }
    Ok(EncoderSample { wheel_speed_mm_s: [vals[0], vals[1], vals[2], vals[3]], voltage_raw: vals[4], current_ma: vals[5] })
}

/// Streaming decoder: feed bytes as they arrive, get samples and errors in order.
#[derive(Debug, Clone)]
pub struct EncoderDecoder {
    lines: LineSplitter,
}

impl Default for EncoderDecoder {
    fn default() -> Self {
        Self { lines: LineSplitter::new(128) }
    }
}

impl EncoderDecoder {
    /// Feeds bytes.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Result<EncoderSample, EncoderError>> {
        self.lines
            .push(bytes)
            .into_iter()
            .filter_map(|e| match e {
                LineEvent::Line(l) if l.trim().is_empty() => None,
                LineEvent::Line(l) => Some(decode_line(&l)),
                LineEvent::Dropped { bytes, reason } => Some(Err(EncoderError::Dropped { bytes, reason })),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn decodes_and_recovers() {
        let mut d = EncoderDecoder::default();
        let out = d.push(b"12.5,-3,4,5,812,1500\r\ngarbage\n\xff\xfe\n1,2,3,4,5,6\n");
        assert_eq!(out.len(), 4);
        assert_eq!(out[0].as_ref().unwrap().wheel_speed_mm_s, [12.5, -3.0, 4.0, 5.0]);
        assert!(out[1].is_err() && out[2].is_err());
        assert_eq!(out[3].as_ref().unwrap().current_ma, 6.0);
        assert!(decode_line("1,2,3,4,5,NaN").is_err());
    }

    proptest! {
        #[test]
        fn valid_lines_survive_garbage(
            samples in proptest::collection::vec(proptest::array::uniform6(-2000i32..2000), 1..20),
            garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..300), 1..20),
        ) {
            let mut stream = Vec::new();
            for (i, s) in samples.iter().enumerate() {
                // Garbage always ends with a newline so it cannot glue onto the next valid line.
                stream.extend_from_slice(&garbage[i % garbage.len()]);
                stream.push(b'\n');
                stream.extend_from_slice(format!("{},{},{},{},{},{}\n", s[0], s[1], s[2], s[3], s[4], s[5]).as_bytes());
            }
            let mut d = EncoderDecoder::default();
            let mut got = Vec::new();
            for chunk in stream.chunks(7) {
                got.extend(d.push(chunk).into_iter().filter_map(Result::ok));
            }
            let want: Vec<[f64; 4]> = samples.iter().map(|s| [s[0], s[1], s[2], s[3]].map(f64::from)).collect();
            let found: Vec<[f64; 4]> = got.iter().map(|g| g.wheel_speed_mm_s).collect();
            // Every valid line is recovered, in order (garbage may by chance decode as extra samples).
            let mut it = found.iter();
            for w in &want {
                prop_assert!(it.any(|f| f == w), "lost sample {:?}", w);
            }
        }
    }
}
