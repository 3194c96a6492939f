//! The `--threads` option of the commands that run in parallel.

/// The most worker threads a command takes: past any machine this runs on, and far short of
/// what starting them would cost (100,000 took a minute before the command began).
pub const MAX_THREADS: usize = 1024;

/// Parses `--threads`: 0 (one per core) up to [`MAX_THREADS`].
pub fn parse(text: &str) -> Result<usize, String> {
    let threads: usize = text.parse().map_err(|err| format!("{err}"))?;
    if threads > MAX_THREADS {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        return Err(format!(
            "at most {MAX_THREADS} (this machine has {cores} cores; 0 means one per core)"
        ));
    }
    Ok(threads)
}
