//! `cargo xtask bench-levels [--rounds N] [cargo bench args]`: criterion benchmarks at both
//! kernel levels side by side, on a CPU with AVX-512: the default build (x86-64-v3) and the
//! AVX-512 one (x86-64-v4) take turns for N rounds (3 unless given), so that a change of the
//! machine's load falls on both; then a table of each benchmark's median over the rounds, its
//! range, and the ratio v3 / v4. The load average is printed before and after each run.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitStatus;
use std::time::SystemTime;

use anyhow::{Context, Result, bail};

use crate::levels::{self, Build};

/// The builds, in the order they take turns.
const BUILDS: [Build; 2] = [Build::Default, Build::Avx512];

/// Runs the rounds and prints the table.
pub fn run(root: &Path, args: &[String]) -> Result<ExitStatus> {
    if !levels::cpu_has_avx512() {
        bail!(
            "this CPU has no AVX-512: both builds run x86-64-v3 here, so there is nothing to compare"
        );
    }
    let (rounds, args) = rounds(args)?;
    println!("bench-levels: {}; {rounds} rounds", levels::cpu_model());
    let mut medians: BTreeMap<String, [Vec<f64>; 2]> = BTreeMap::new();
    for round in 1..=rounds {
        for (i, build) in BUILDS.into_iter().enumerate() {
            let before = load_average();
            let began = SystemTime::now();
            let status = build.cargo(root, &["bench"], &args)?;
            if !status.success() {
                return Ok(status);
            }
            for (id, median) in estimates_since(&build.target(root).join("criterion"), began)? {
                medians.entry(id).or_default()[i].push(median);
            }
            println!(
                "bench-levels: round {round} of {rounds} on {}: load average {before} before, {} after",
                build.level(),
                load_average()
            );
        }
    }
    println!("\n| benchmark | x86-64-v3 | x86-64-v4 | v3 / v4 |\n|---|---|---|---|");
    for (id, [v3, v4]) in &medians {
        if let (Some(a), Some(b)) = (median(v3), median(v4)) {
            println!(
                "| {id} | {} | {} | {:.2} |",
                shown(v3, a),
                shown(v4, b),
                a / b
            );
        }
    }
    Ok(ExitStatus::default())
}

/// `--rounds N` out of `args` (3 if absent), and the rest.
fn rounds(args: &[String]) -> Result<(usize, Vec<String>)> {
    let Some(at) = args.iter().position(|a| a == "--rounds") else {
        return Ok((3, args.to_vec()));
    };
    let value = args.get(at + 1).context("--rounds needs a number")?;
    let rounds: usize = value
        .parse()
        .ok()
        .filter(|n| *n > 0)
        .with_context(|| format!("--rounds {value}: not a positive whole number"))?;
    let rest = [&args[..at], &args[at + 2..]].concat();
    Ok((rounds, rest))
}

/// Every benchmark's median (ns) that criterion wrote under `criterion` since `began`, by id
/// (its folder below `criterion`).
fn estimates_since(criterion: &Path, began: SystemTime) -> Result<Vec<(String, f64)>> {
    let mut found = Vec::new();
    let mut folders = vec![criterion.to_path_buf()];
    while let Some(folder) = folders.pop() {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                folders.push(path);
                continue;
            }
            let fresh = entry
                .metadata()
                .and_then(|m| m.modified())
                .is_ok_and(|t| t >= began);
            if !fresh || !path.ends_with("new/estimates.json") {
                continue;
            }
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            let json: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not criterion's estimates", path.display()))?;
            let median = json["median"]["point_estimate"]
                .as_f64()
                .with_context(|| format!("{}: no median", path.display()))?;
            let id = path
                .parent()
                .and_then(Path::parent)
                .and_then(|p| p.strip_prefix(criterion).ok())
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            found.push((id, median));
        }
    }
    Ok(found)
}

/// The median of `values`.
fn median(values: &[f64]) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    (n > 0).then(|| (sorted[(n - 1) / 2] + sorted[n / 2]) / 2.0)
}

/// `median ms (lowest–highest)`.
fn shown(values: &[f64], median: f64) -> String {
    let ms = |ns: f64| ns * 1e-6;
    let low = values.iter().copied().fold(f64::INFINITY, f64::min);
    let high = values.iter().copied().fold(0.0, f64::max);
    format!("{:.2} ms ({:.2}–{:.2})", ms(median), ms(low), ms(high))
}

/// The 1-, 5- and 15-minute load averages (`?` where unknown).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|text| {
            text.split_whitespace()
                .take(3)
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_else(|| "?".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_are_taken_out_and_a_median_is_the_middle() {
        let args: Vec<String> = ["-p", "x", "--rounds", "5", "--", "f"]
            .map(String::from)
            .into();
        let (rounds_found, rest) = rounds(&args).unwrap();
        assert_eq!(
            (rounds_found, rest),
            (5, ["-p", "x", "--", "f"].map(String::from).into())
        );
        assert_eq!(
            rounds(&["--rounds".into(), "0".into()])
                .unwrap_err()
                .to_string(),
            "--rounds 0: not a positive whole number"
        );
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0]), Some(2.5));
        assert_eq!(median(&[]), None);
        assert_eq!(shown(&[1e6, 3e6], 2e6), "2.00 ms (1.00–3.00)");
    }
}
