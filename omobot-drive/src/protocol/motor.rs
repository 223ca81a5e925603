//! The motor board's command line: `pwm_fl,pwm_fr,pwm_rl,pwm_rr\n`, integers in −255…255.

use crate::controller::PwmCommand;

/// Errors decoding a command line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MotorLineError {
    /// Not four comma-separated fields.
    #[error("motor command `{0}`: expected 4 comma-separated integers")]
    FieldCount(String),
    /// A field is not an integer in −255…255.
    #[error("motor command `{line}`: field {field} is not an integer in -255..=255")]
    BadField {
        /// The line.
        line: String,
        /// 1-based field.
        field: usize,
    },
}

/// Encodes a command as the board reads it (values clamped to −255…255).
///
/// ```
/// use omobot_drive::PwmCommand;
/// use omobot_drive::protocol::motor::encode;
/// assert_eq!(encode(&PwmCommand { pwm: [120, -80, 300, 0] }), "120,-80,255,0\n");
/// ```
pub fn encode(command: &PwmCommand) -> String {
    let p = command.pwm.map(|v| v.clamp(-255, 255));
    format!("{},{},{},{}\n", p[0], p[1], p[2], p[3])
}

/// Decodes one command line (without or with its newline).
pub fn decode(line: &str) -> Result<PwmCommand, MotorLineError> {
    let line = line.trim_end_matches(['\n', '\r']);
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != 4 {
        return Err(MotorLineError::FieldCount(line.to_string()));
    }
    let mut pwm = [0i32; 4];
    for (i, f) in fields.iter().enumerate() {
        pwm[i] = f
            .trim()
            .parse::<i32>()
            .ok()
            .filter(|v| (-255..=255).contains(v))
            .ok_or_else(|| MotorLineError::BadField { line: line.to_string(), field: i + 1 })?;
    }
    Ok(PwmCommand { pwm })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn round_trip(p in proptest::array::uniform4(-255i32..=255)) {
            let c = PwmCommand { pwm: p };
            prop_assert_eq!(decode(&encode(&c)).unwrap(), c);
        }

        #[test]
        fn garbage_never_panics(s in "\\PC{0,80}") {
            let _ = decode(&s);
        }
    }

    #[test]
    fn rejects_bad_lines() {
        assert!(matches!(decode("1,2,3"), Err(MotorLineError::FieldCount(_))));
        assert!(matches!(decode("1,2,3,256"), Err(MotorLineError::BadField { field: 4, .. })));
        assert!(matches!(decode("1,x,3,4"), Err(MotorLineError::BadField { field: 2, .. })));
    }
}
