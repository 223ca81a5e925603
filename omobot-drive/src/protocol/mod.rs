//! Serial protocols of the Omobot boards: streaming codecs that resynchronise after garbage and
//! never panic on input.
//!
//! - [`motor`]: the motor board's ASCII command line `pwm_fl,pwm_fr,pwm_rl,pwm_rr\n` (115200 baud).
//! - [`encoder`]: the encoder board's ASCII sample line (57600 baud).
//! - [`ld19`]: the LD19 LiDAR's 47-byte binary packets (230400 baud).

pub mod encoder;
pub mod ld19;
pub mod line;
pub mod motor;
