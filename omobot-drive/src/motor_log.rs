//! Reading motor identification logs: CSV without a header, one sample per line.
//!
//! Two layouts, told apart by their column count:
//! - 5 columns: PWM, then the measured speeds of wheels 1–4 (FL, FR, RL, RR), rad/s
//!   (`pwmX_vs_W.csv`, `pwm_angspeed_data.csv`);
//! - 8 columns: speed, PWM pairs per wheel (`pwm_angspeed_data_pos.csv`, `_neg.csv`).
//!
//! Blank lines are skipped; cells may carry spaces. Anything else that is not a finite number,
//! and rows of the wrong length, are errors naming the file and line.

use std::path::{Path, PathBuf};

/// One logged sample: the PWM command of each wheel and its measured speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorSample {
    /// PWM per wheel (FL, FR, RL, RR).
    pub pwm: [f64; 4],
    /// Speed per wheel, rad/s.
    pub speed_rad_s: [f64; 4],
}

/// A parsed log.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorLog {
    /// Where it came from (for messages).
    pub source: PathBuf,
    /// Samples in file order.
    pub samples: Vec<MotorSample>,
}

/// What is wrong with one line of a log.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LineFault {
    /// A cell that does not parse as a number.
    #[error("column {column}: `{cell}` is not a number")]
    NotANumber {
        /// 1-based column.
        column: usize,
        /// The cell's text.
        cell: String,
        /// Why it did not parse.
        #[source]
        source: std::num::ParseFloatError,
    },
    /// A cell that parses to an infinite or NaN value.
    #[error("column {column}: `{cell}` is not finite")]
    NotFinite {
        /// 1-based column.
        column: usize,
        /// The cell's text.
        cell: String,
    },
    /// A row with neither 5 nor 8 cells.
    #[error("{found} columns; expected 5 (PWM, 4 speeds) or 8 (speed, PWM per wheel)")]
    ColumnCount {
        /// Cells found.
        found: usize,
    },
    /// A row whose width differs from the rows before it.
    #[error("{found} columns after rows of {previous}")]
    WidthChanged {
        /// Cells found.
        found: usize,
        /// Cells of the earlier rows.
        previous: usize,
    },
    /// A PWM outside −255…255.
    #[error("PWM outside −255…255")]
    PwmOutOfRange,
}

/// The largest motor log read, bytes (16 MiB: about 500 000 rows, 1.5 h at 100 Hz).
pub const MAX_MOTOR_LOG_BYTES: u64 = 16 << 20;

/// Errors reading a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be read: missing, not a regular file, larger than
    /// [`MAX_MOTOR_LOG_BYTES`] or not UTF-8 text.
    #[error("reading motor log {path}")]
    Io {
        /// File.
        path: PathBuf,
        /// What failed.
        #[source]
        source: omobot_core::FileError,
    },
    /// A line is malformed.
    #[error("{path}:{line}: {fault}")]
    Parse {
        /// File.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong (its own cause, if any, is its `source()`).
        fault: LineFault,
    },
    /// The file holds no samples.
    #[error("{path}: no samples")]
    Empty {
        /// File.
        path: PathBuf,
    },
}

impl MotorLog {
    /// Reads a log file (a regular file of at most [`MAX_MOTOR_LOG_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, LogError> {
        let text = omobot_core::read_bounded_text(path, MAX_MOTOR_LOG_BYTES)
            .map_err(|source| LogError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    /// Parses log text; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Self, LogError> {
        let err = |line: usize, fault: LineFault| LogError::Parse { path: source.to_path_buf(), line, fault };
        let mut samples = Vec::new();
        let mut width: Option<usize> = None;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            let mut cells = Vec::with_capacity(8);
            for (c, cell) in line.split(',').enumerate() {
                let cell = cell.trim();
                let column = c + 1;
                let v: f64 =
                    cell.parse().map_err(|source| err(line_no, LineFault::NotANumber { column, cell: cell.to_owned(), source }))?;
                if !v.is_finite() {
                    return Err(err(line_no, LineFault::NotFinite { column, cell: cell.to_owned() }));
                }
                cells.push(v);
            }
            if cells.len() != 5 && cells.len() != 8 {
                return Err(err(line_no, LineFault::ColumnCount { found: cells.len() }));
            }
            match width {
                Some(w) if w != cells.len() => return Err(err(line_no, LineFault::WidthChanged { found: cells.len(), previous: w })),
                _ => width = Some(cells.len()),
            }
            let sample = if cells.len() == 5 {
                MotorSample { pwm: [cells[0]; 4], speed_rad_s: [cells[1], cells[2], cells[3], cells[4]] }
            } else {
                MotorSample { pwm: [cells[1], cells[3], cells[5], cells[7]], speed_rad_s: [cells[0], cells[2], cells[4], cells[6]] }
            };
            if sample.pwm.iter().any(|p| p.abs() > 255.0) {
                return Err(err(line_no, LineFault::PwmOutOfRange));
            }
            samples.push(sample);
        }
        if samples.is_empty() {
            return Err(LogError::Empty { path: source.to_path_buf() });
        }
        Ok(Self { source: source.to_path_buf(), samples })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn parse(s: &str) -> Result<MotorLog, LogError> {
        MotorLog::parse(s, Path::new("log.csv"))
    }

    #[test]
    fn reads_both_layouts() {
        let a = parse("-255.000000,-3.72,-3.89,-3.78,-3.84\n\n   \n-95.000000 ,-2.72,-2.73,-2.94,-2.92\n").unwrap();
        assert_eq!(a.samples.len(), 2);
        assert_eq!(a.samples[1].pwm, [-95.0; 4]);
        assert_eq!(a.samples[1].speed_rad_s[2], -2.94);
        let b = parse("1.44,50,1.38,50,1.37,50,1.40,50\n").unwrap();
        assert_eq!(b.samples[0].pwm, [50.0; 4]);
        assert_eq!(b.samples[0].speed_rad_s, [1.44, 1.38, 1.37, 1.40]);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = parse("100,1,2,3,4\n110,1,x,3,4\n").unwrap_err();
        assert_eq!(e.to_string(), "log.csv:2: column 3: `x` is not a number");
        let e = parse("100,1,2,3,4\n110,1,NaN,3,4\n").unwrap_err();
        assert!(e.to_string().starts_with("log.csv:2:") && e.to_string().contains("not finite"));
        let e = parse("100,1,2,3,4\n110,1,2\n").unwrap_err();
        assert!(e.to_string().starts_with("log.csv:2:"));
        let e = parse("1,50,1,50,1,50,1,50\n100,1,2,3,4\n").unwrap_err();
        assert!(e.to_string().contains("after rows of 8"));
        assert!(matches!(parse("\n\n").unwrap_err(), LogError::Empty { path } if path == Path::new("log.csv")));
        assert!(matches!(parse("300,1,2,3,4\n"), Err(LogError::Parse { line: 1, fault: LineFault::PwmOutOfRange, .. })));
        // Causes are kept: the float parse error behind a bad cell, the I/O error behind a missing file.
        let e = parse("100,1,x,3,4\n").unwrap_err();
        let LogError::Parse { fault, .. } = &e else { panic!("{e:?}") };
        assert!(matches!(fault, LineFault::NotANumber { column: 3, .. }));
        assert!(std::error::Error::source(fault).is_some());
        let missing = MotorLog::read(Path::new("/nonexistent/omobot/log.csv")).unwrap_err();
        assert!(
            matches!(&missing, LogError::Io { source: omobot_core::FileError::Io(io), .. } if io.kind() == std::io::ErrorKind::NotFound)
        );
    }

    #[test]
    fn logs_are_read_with_a_bound() {
        // Regression (#13): logs were read whole whatever their size or kind (a FIFO blocked).
        let dir = tempfile::tempdir().unwrap();
        let e = MotorLog::read(dir.path()).unwrap_err();
        assert!(matches!(&e, LogError::Io { source: omobot_core::FileError::NotRegular { kind: "directory" }, .. }), "{e:?}");
        let big = dir.path().join("big.csv");
        std::fs::File::create(&big).unwrap().set_len(MAX_MOTOR_LOG_BYTES + 1).unwrap();
        let e = MotorLog::read(&big).unwrap_err();
        assert!(matches!(&e, LogError::Io { source: omobot_core::FileError::TooLarge { .. }, .. }), "{e:?}");
        assert!(std::error::Error::source(&e).unwrap().to_string().contains("16 MiB"));
        let latin1 = dir.path().join("latin1.csv");
        std::fs::write(&latin1, b"100,1,2,3,4\n\xe9\n").unwrap();
        assert!(matches!(MotorLog::read(&latin1), Err(LogError::Io { source: omobot_core::FileError::NotUtf8(_), .. })));
    }

    proptest! {
        #[test]
        fn never_panics(s in "[0-9eE+\\-., \\n\\tNa]{0,300}") {
            let _ = parse(&s);
        }

        #[test]
        fn never_panics_on_any_text(s in "\\PC{0,200}") {
            let _ = parse(&s);
        }
    }
}
