//! The CPU time this process has used, all threads together: what a benchmark reads around a
//! block of frames to tell how busy a runtime keeps the cores, idle gaps included (ONNX Runtime's
//! pool threads can spin between frames).

use std::time::Duration;

/// Linux reports process times in clock ticks of 1/100 s (`USER_HZ`, fixed for `/proc`).
const TICKS_PER_SECOND: u64 = 100;

/// User plus system CPU time of this process so far, from `/proc/self/stat`, with the 10 ms
/// resolution Linux gives there (read it around a block of work, not one short call). `None`
/// where there is no such file or it does not parse.
pub fn process_cpu_time() -> Option<Duration> {
    parse_stat(&std::fs::read_to_string("/proc/self/stat").ok()?)
}

/// utime + stime from one `/proc/<pid>/stat` line. The command name (field 2) is in parentheses
/// and may hold spaces or parentheses, so fields are counted from its last `)`.
fn parse_stat(stat: &str) -> Option<Duration> {
    let after_name = &stat[stat.rfind(')')? + 1..];
    let mut fields = after_name.split_whitespace();
    // After the name: state (field 3), …, utime (field 14), stime (field 15).
    let utime: u64 = fields.nth(11)?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    let ticks = utime.checked_add(stime)?;
    Some(Duration::from_millis(ticks.checked_mul(1000 / TICKS_PER_SECOND)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_counted_after_the_last_parenthesis() {
        let line = "4242 (a (b) c) S 1 4242 4242 0 -1 4194560 500 0 0 0 123 45 0 0 20 0 3 0 100 0 0";
        assert_eq!(parse_stat(line), Some(Duration::from_millis(1680)));
        assert_eq!(parse_stat("no parenthesis at all"), None);
        assert_eq!(parse_stat("1 (x) S 1 2"), None);
        assert_eq!(parse_stat("1 (x) S 1 1 1 0 -1 0 0 0 0 0 zz 4"), None);
    }

    #[test]
    fn this_process_has_a_cpu_time_that_grows_with_work() {
        // Busy until the clock moves 20 ms (two ticks); on a loaded machine that takes longer
        // than 20 ms of wall time, so the bound is generous and only the growth is asserted.
        let before = process_cpu_time().expect("Linux has /proc/self/stat");
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        let mut x = 0u64;
        let mut now = before;
        while now < before + Duration::from_millis(20) && std::time::Instant::now() < deadline {
            for _ in 0..100_000 {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            }
            now = process_cpu_time().expect("still there");
        }
        assert!(now >= before + Duration::from_millis(20), "{before:?} -> {now:?}");
    }
}
