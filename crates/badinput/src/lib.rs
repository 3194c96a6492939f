//! Seeded bad inputs for the loaders' tests: from one valid file, a stream of cases of the
//! kinds a user (or a failing disk) produces — truncated, bytes flipped, ranges deleted or
//! repeated, random garbage, empty, huge, another kind of file, and for text the numbers
//! replaced by extremes (NaN, infinities, 1e308, −1, 0, 1e11) and lines dropped or doubled.
//!
//! ```
//! use subdiff_badinput::{Kind, cases};
//!
//! let valid = b"steps = 20\nrate = 0.5\n";
//! let all: Vec<_> = cases(valid, &[], 200, 7).collect();
//! assert_eq!(all.len(), 200);
//! assert!(all.iter().any(|c| c.kind == Kind::Empty));
//! assert!(all.iter().any(|c| c.kind == Kind::Number && c.bytes != valid));
//! ```

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What was done to the valid input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// Cut at a random length.
    Truncated,
    /// One to eight bytes set to random values.
    Flipped,
    /// A random range removed.
    Deleted,
    /// A random range copied in again elsewhere.
    Repeated,
    /// Random bytes of a random length (up to 4 KiB).
    Random,
    /// No bytes.
    Empty,
    /// The input repeated to over 4 MiB.
    Huge,
    /// A file of another kind (one of the `others` given).
    WrongKind,
    /// A number of the text replaced by an extreme value.
    Number,
    /// A line of the text dropped or doubled.
    Line,
}

impl Kind {
    /// Every kind, in the order the table of `docs/reliability.md` lists them.
    pub const ALL: [Kind; 10] = [
        Kind::Truncated,
        Kind::Flipped,
        Kind::Deleted,
        Kind::Repeated,
        Kind::Random,
        Kind::Empty,
        Kind::Huge,
        Kind::WrongKind,
        Kind::Number,
        Kind::Line,
    ];
}

/// One bad input.
#[derive(Debug, Clone)]
pub struct Case {
    /// Its index in the stream (to reproduce it: the same valid input, others and seed).
    pub index: usize,
    /// What was done.
    pub kind: Kind,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// The values a number of a text file becomes.
const EXTREMES: [&str; 12] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-1",
    "0",
    "100000000000",
    "-100000000000",
    "1e-320",
    "18446744073709551615",
    "0.0",
];

/// `count` cases made from `valid` (and from the other kinds of file `others`), drawn from
/// `seed`: the same arguments give the same cases. Huge cases are at most one in a hundred.
pub fn cases<'a>(
    valid: &'a [u8],
    others: &'a [Vec<u8>],
    count: usize,
    seed: u64,
) -> impl Iterator<Item = Case> + 'a {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count).map(move |index| {
        let kind = match index % 100 {
            0 => Kind::Huge,
            1 => Kind::Empty,
            2 if !others.is_empty() => Kind::WrongKind,
            _ => Kind::ALL[rng.random_range(0..5)].or_text(&mut rng, valid),
        };
        let bytes = mutate(kind, valid, others, &mut rng);
        Case { index, kind, bytes }
    })
}

impl Kind {
    /// For a text input, half of the byte-level kinds become text-level ones.
    fn or_text(self, rng: &mut impl Rng, valid: &[u8]) -> Kind {
        if std::str::from_utf8(valid).is_ok() && rng.random_bool(0.5) {
            if rng.random_bool(0.7) {
                Kind::Number
            } else {
                Kind::Line
            }
        } else {
            self
        }
    }
}

fn mutate(kind: Kind, valid: &[u8], others: &[Vec<u8>], rng: &mut impl Rng) -> Vec<u8> {
    let len = valid.len();
    let point = |rng: &mut dyn rand::Rng| rng.random_range(0..=len);
    match kind {
        Kind::Truncated => valid[..point(rng)].to_vec(),
        Kind::Flipped => {
            let mut bytes = valid.to_vec();
            for _ in 0..rng.random_range(1..=8) {
                if !bytes.is_empty() {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] = rng.random();
                }
            }
            bytes
        }
        Kind::Deleted => {
            let (a, b) = ordered(point(rng), point(rng));
            [&valid[..a], &valid[b..]].concat()
        }
        Kind::Repeated => {
            let (a, b) = ordered(point(rng), point(rng));
            let at = point(rng);
            [&valid[..at], &valid[a..b], &valid[at..]].concat()
        }
        Kind::Random => (0..rng.random_range(0..4096))
            .map(|_| rng.random())
            .collect(),
        Kind::Empty => Vec::new(),
        Kind::Huge => valid
            .iter()
            .copied()
            .cycle()
            .take((4 << 20) + len + 1)
            .collect(),
        Kind::WrongKind => others[rng.random_range(0..others.len())].clone(),
        Kind::Number => replace_number(valid, rng),
        Kind::Line => change_line(valid, rng),
    }
}

fn ordered(a: usize, b: usize) -> (usize, usize) {
    (a.min(b), a.max(b))
}

/// The text with one of its numbers (a run of digits, with its sign, point and exponent)
/// replaced by an extreme value.
fn replace_number(valid: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    let text = String::from_utf8_lossy(valid);
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = if i > 0 && bytes[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            let mut end = i;
            while end < bytes.len()
                && (bytes[end].is_ascii_alphanumeric() || b".+-_".contains(&bytes[end]))
            {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    if spans.is_empty() {
        return valid.to_vec();
    }
    let (start, end) = spans[rng.random_range(0..spans.len())];
    let extreme = EXTREMES[rng.random_range(0..EXTREMES.len())];
    [&bytes[..start], extreme.as_bytes(), &bytes[end..]].concat()
}

/// The text with one line dropped or doubled.
fn change_line(valid: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    let text = String::from_utf8_lossy(valid);
    let mut lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return valid.to_vec();
    }
    let i = rng.random_range(0..lines.len());
    if rng.random_bool(0.5) {
        lines.remove(i);
    } else {
        lines.insert(i, lines[i]);
    }
    lines.join("\n").into_bytes()
}

/// How the loader took each case, for the tally and the report.
#[derive(Debug, Default, Clone)]
pub struct Tally {
    /// Cases by kind: (cases, accepted, refused with an error).
    pub by_kind: std::collections::BTreeMap<Kind, (usize, usize, usize)>,
}

impl Tally {
    /// Records a case of `kind`, accepted or not.
    pub fn record(&mut self, kind: Kind, accepted: bool) {
        let entry = self.by_kind.entry(kind).or_default();
        entry.0 += 1;
        if accepted {
            entry.1 += 1;
        } else {
            entry.2 += 1;
        }
    }

    /// All cases.
    pub fn total(&self) -> usize {
        self.by_kind.values().map(|v| v.0).sum()
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (kind, (cases, accepted, refused)) in &self.by_kind {
            writeln!(
                f,
                "{kind:?}: {cases} cases, {accepted} accepted, {refused} refused"
            )?;
        }
        Ok(())
    }
}

/// Feeds each case to `load` as the file `dir/<file_name>` and tallies the outcomes.
///
/// Fails (with the case's index and kind, to reproduce it) on the first case that makes `load`
/// panic, or whose error names neither the file nor its folder (a checkpoint is a folder of
/// two files): every refusal must say where the bad input is.
/// `load` returns `Ok` when it accepts the input, or the error's message.
pub fn feed(
    dir: &std::path::Path,
    file_name: &str,
    cases: impl Iterator<Item = Case>,
    mut load: impl FnMut(&std::path::Path) -> Result<(), String>,
) -> Result<Tally, String> {
    let path = dir.join(file_name);
    let mut tally = Tally::default();
    // A panic is a failure of the suite, reported below: keep the default hook's backtrace
    // out of the output of the cases that pass.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failure = None;
    for case in cases {
        if let Err(err) = std::fs::write(&path, &case.bytes) {
            failure = Some(format!("cannot write {}: {err}", path.display()));
            break;
        }
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load(&path)));
        match outcome {
            Ok(Ok(())) => tally.record(case.kind, true),
            Ok(Err(message)) if message.contains(&dir.display().to_string()) => {
                tally.record(case.kind, false)
            }
            Ok(Err(message)) => {
                failure = Some(format!(
                    "case {} ({:?}): the error names neither {} nor its folder: {message}",
                    case.index,
                    case.kind,
                    path.display()
                ));
                break;
            }
            Err(panic) => {
                let what = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                failure = Some(format!(
                    "case {} ({:?}) panicked: {what}",
                    case.index, case.kind
                ));
                break;
            }
        }
    }
    std::panic::set_hook(hook);
    failure.map_or(Ok(tally), Err)
}
