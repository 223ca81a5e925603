//! Shared by the fuzz tests (`omobot-*/tests/fuzz_*.rs`, through `#[path]`): the case count, byte
//! mutations of a valid sample, and the checks every parser must pass — it does not panic, and each
//! error it returns (and each cause behind it) has a message.
//!
//! The case count is `PROPTEST_CASES`, else a small default so that CI stays fast;
//! `scripts/fuzz.sh MINUTES` runs the same tests with many cases. A failure prints the minimal
//! failing input; a panic in the code under test fails with a reason starting `panic:`.
#![allow(dead_code)]

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestCaseError};

/// The largest generated or mutated input, bytes.
pub const MAX_INPUT_BYTES: usize = 64 * 1024;

/// Cases per property: `PROPTEST_CASES`, else `default`. No regression files are written (a
/// failure's minimal input is printed and goes into a named regression test instead).
pub fn config(default: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(default);
    Config { cases, failure_persistence: None, ..Config::default() }
}

/// Tokens that parsers tend to mishandle: number edges, YAML/JSON/CSV syntax, PGM and JPEG
/// markers, the LD19 header, line ends, NUL and invalid UTF-8.
const TOKENS: &[&[u8]] = &[
    b"-",
    b"0",
    b"-0",
    b"-1",
    b"255",
    b"256",
    b"65535",
    b"65536",
    b"20000",
    b"2147483648",
    b"4294967296",
    b"18446744073709551616",
    b"1e308",
    b"1e309",
    b"-1e309",
    b"5e-324",
    b"nan",
    b"NaN",
    b".nan",
    b"inf",
    b".inf",
    b"-.inf",
    b"null",
    b"~",
    b"true",
    b"\n",
    b"\r\n",
    b"\r",
    b" ",
    b"\t",
    b",",
    b":",
    b": ",
    b"- ",
    b"---\n",
    b"...",
    b"[",
    b"]",
    b"{",
    b"}",
    b"\"",
    b"'",
    b"\\u0000",
    b"#",
    b"&a ",
    b"*a",
    b"<<: ",
    b"!!binary ",
    b"? ",
    b"|\n",
    b"\0",
    b"\xff",
    b"\xc3",
    b"\xef\xbb\xbf",
    b"P5",
    b"P2",
    b"\x54\x2c",
    b"\xff\xd8",
    b"\xff\xd9",
    b"\xff\xda",
    b"\xff\xc0",
    b"IHDR",
    b"IDAT",
    b"IEND",
];

/// One edit of a byte string. Positions are [`Index`]es, scaled to the current length.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip one bit of a byte.
    FlipBit(Index, u8),
    /// Overwrite a byte.
    SetByte(Index, u8),
    /// Insert random bytes.
    Insert(Index, Vec<u8>),
    /// Insert one of [`TOKENS`].
    InsertToken(Index, Index),
    /// Delete up to this many bytes.
    Delete(Index, usize),
    /// Cut the input here.
    Truncate(Index),
    /// Copy a slice of up to this many bytes from one place to another.
    Duplicate(Index, usize, Index),
    /// Swap two bytes.
    Swap(Index, Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<Index>(), 0u8..8).prop_map(|(i, bit)| Mutation::FlipBit(i, 1 << bit)),
        (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::SetByte(i, b)),
        (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<Index>(), any::<Index>()).prop_map(|(i, t)| Mutation::InsertToken(i, t)),
        (any::<Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), 1usize..256, any::<Index>()).prop_map(|(a, n, b)| Mutation::Duplicate(a, n, b)),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
    ]
}

/// Applies `mutations` to `sample`, keeping the result within [`MAX_INPUT_BYTES`].
pub fn apply(sample: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut b = sample.to_vec();
    // A position in 0..=len (insertions may go at the end).
    let at = |i: &Index, len: usize| i.index(len + 1);
    for m in mutations {
        let len = b.len();
        match m {
            Mutation::FlipBit(i, bit) if len > 0 => b[i.index(len)] ^= bit,
            Mutation::SetByte(i, v) if len > 0 => b[i.index(len)] = *v,
            Mutation::Insert(i, bytes) => {
                let p = at(i, len);
                b.splice(p..p, bytes.iter().copied());
            }
            Mutation::InsertToken(i, t) => {
                let p = at(i, len);
                b.splice(p..p, TOKENS[t.index(TOKENS.len())].iter().copied());
            }
            Mutation::Delete(i, n) if len > 0 => {
                let p = i.index(len);
                b.drain(p..(p + n).min(len));
            }
            Mutation::Truncate(i) => b.truncate(at(i, len)),
            Mutation::Duplicate(from, n, to) if len > 0 => {
                let p = from.index(len);
                let slice = b[p..(p + n).min(len)].to_vec();
                let q = at(to, len);
                b.splice(q..q, slice);
            }
            Mutation::Swap(x, y) if len > 0 => b.swap(x.index(len), y.index(len)),
            _ => {}
        }
        b.truncate(MAX_INPUT_BYTES);
    }
    b
}

/// One of `samples` with 1 to 8 random edits.
pub fn mutated(samples: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    assert!(!samples.is_empty(), "mutated() needs a sample");
    (any::<Index>(), proptest::collection::vec(mutation(), 1..=8)).prop_map(move |(s, ms)| apply(&samples[s.index(samples.len())], &ms))
}

/// [`mutated`] as text (invalid UTF-8 replaced), for parsers of `&str`.
pub fn mutated_text(samples: Vec<String>) -> impl Strategy<Value = String> {
    mutated(samples.into_iter().map(String::into_bytes).collect()).prop_map(|b| String::from_utf8_lossy(&b).into_owned())
}

/// Arbitrary bytes, up to `max` (at most [`MAX_INPUT_BYTES`]).
pub fn bytes(max: usize) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(any::<u8>(), 0..=max.min(MAX_INPUT_BYTES))
}

/// Arbitrary text: printable characters of any script, or the pieces of `samples` (lines and
/// punctuation-split words) and [`TOKENS`] strung together at random, up to `max_pieces`.
pub fn text(samples: &[&str], max_pieces: usize) -> impl Strategy<Value = String> {
    let mut pieces: Vec<String> = TOKENS.iter().map(|t| String::from_utf8_lossy(t).into_owned()).collect();
    for s in samples {
        pieces.extend(s.split_inclusive('\n').map(str::to_owned));
        pieces.extend(s.split_inclusive([' ', ',', ':', '\n', '[', ']', '{', '}', '"']).map(str::to_owned));
    }
    pieces.sort();
    pieces.dedup();
    prop_oneof![
        proptest::string::string_regex(&format!("\\PC{{0,{max_pieces}}}")).unwrap_or_else(|e| panic!("regex: {e}")),
        proptest::collection::vec(proptest::sample::select(pieces), 0..=max_pieces).prop_map(|p| p.concat()),
    ]
}

/// Feeds `bytes` to a streaming decoder's `push` in chunks of the given sizes (cycled), with
/// [`no_panic`], collecting what it returns.
pub fn feed<T>(what: &str, bytes: &[u8], chunks: &[usize], mut push: impl FnMut(&[u8]) -> Vec<T>) -> Result<Vec<T>, TestCaseError> {
    let mut out = Vec::new();
    let mut rest = bytes;
    for n in chunks.iter().cycle() {
        if rest.is_empty() {
            break;
        }
        let (chunk, tail) = rest.split_at((*n).clamp(1, rest.len()));
        rest = tail;
        out.extend(no_panic(what, || push(chunk))?);
    }
    Ok(out)
}

/// Equal to about 1 ulp: serde_json's default float parsing (its `float_roundtrip` feature is
/// off) may give back the neighbour of the number it wrote.
pub fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y || (x - y).abs() <= 2.0 * f64::EPSILON * x.abs().max(y.abs()))
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(non-string payload)".to_owned())
}

/// Runs `f`, failing the case with `panic: <what>: …` if it panics.
pub fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .map_err(|p| TestCaseError::fail(format!("panic: {what}: {}", panic_message(p.as_ref()))))
}

/// Fails the case unless the error and every cause in its chain has a non-empty message.
pub fn check_message(what: &str, e: &(dyn std::error::Error + 'static)) -> Result<(), TestCaseError> {
    let mut level: Option<&(dyn std::error::Error + 'static)> = Some(e);
    let mut depth = 0;
    while let Some(err) = level {
        if err.to_string().trim().is_empty() {
            return Err(TestCaseError::fail(format!("{what}: error at depth {depth} has an empty message: {err:?}")));
        }
        level = err.source();
        depth += 1;
    }
    Ok(())
}

/// Runs a parser: no panic, and an error must say something. `Ok(Some(value))` on success.
pub fn parse<T, E: std::error::Error + 'static>(what: &str, f: impl FnOnce() -> Result<T, E>) -> Result<Option<T>, TestCaseError> {
    match no_panic(what, f)? {
        Ok(v) => Ok(Some(v)),
        Err(e) => check_message(what, &e).map(|()| None),
    }
}
