//! `--shard I/N`: this process does part I of N of a job, for `collect` and `table`.

/// Parses `I/N` with 0 ≤ I < N.
pub fn parse(text: &str) -> Result<(usize, usize), String> {
    let parsed = text
        .split_once('/')
        .and_then(|(i, n)| Some((i.parse().ok()?, n.parse().ok()?)));
    match parsed {
        Some((i, n)) if i < n => Ok((i, n)),
        _ => Err(format!("`{text}`: expected I/N with 0 ≤ I < N, e.g. 0/4")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_is_i_of_n_with_i_below_n() {
        assert_eq!(parse("0/1"), Ok((0, 1)));
        assert_eq!(parse("3/4"), Ok((3, 4)));
        for bad in ["4/4", "0/0", "1", "a/2", "1/b", "-1/2", ""] {
            let err = parse(bad).unwrap_err();
            assert!(err.contains("expected I/N"), "{bad}: {err}");
        }
    }
}
