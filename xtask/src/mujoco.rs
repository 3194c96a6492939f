//! `cargo xtask setup`: puts MuJoCo's shared library where the workspace's cargo configuration
//! looks for it (`.mujoco/lib`, see `.cargo/config.toml`).
//!
//! The library comes from the PyPI wheel `mujoco==3.17.0` (manylinux x86_64), fetched with pip
//! and checked against a pinned sha256; or, when `SUBDIFF_MUJOCO_DIR` names a folder holding
//! `libmujoco.so.3.17.0`, from that existing install, linked in place.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail, ensure};
use sha2::{Digest, Sha256};

/// The MuJoCo release that mujoco-rs 7.0.0 binds.
pub const VERSION: &str = "3.17.0";
/// The environment variable naming an existing MuJoCo install to use instead of the wheel.
pub const DIR_VAR: &str = "SUBDIFF_MUJOCO_DIR";

const LIBRARY: &str = "libmujoco.so.3.17.0";
const LINK: &str = "libmujoco.so";
const WHEEL: &str = "mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl";
const WHEEL_SHA256: &str = "d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874";
const LIBRARY_IN_WHEEL: &str = "mujoco/libmujoco.so.3.17.0";
const LIBRARY_SHA256: &str = "23496b023ee80fb61ab71167e94bc649f9941710fde96b18bb8204fb332523ad";

/// The folder, inside the repository, that holds `libmujoco.so` after setup.
pub fn lib_dir(root: &Path) -> PathBuf {
    root.join(".mujoco").join("lib")
}

/// Makes `.mujoco/lib` hold MuJoCo 3.17.0; quick and silent when it already does.
pub fn setup(root: &Path) -> Result<()> {
    let lib_dir = lib_dir(root);
    if let Some(dir) = std::env::var_os(DIR_VAR) {
        return link_existing(Path::new(&dir), &lib_dir);
    }
    let library = lib_dir.join(LIBRARY);
    if library.is_file() && sha256_file(&library)? == LIBRARY_SHA256 {
        return ensure_link(&lib_dir, LIBRARY);
    }
    ensure!(
        cfg!(all(target_os = "linux", target_arch = "x86_64")),
        "the MuJoCo wheel pinned here is for x86_64 Linux only; on this platform install \
         MuJoCo {VERSION} yourself and set {DIR_VAR} to the folder holding its shared library"
    );
    eprintln!(
        "setup: fetching MuJoCo {VERSION} (PyPI wheel) into {}",
        lib_dir.display()
    );
    let download = root.join(".mujoco").join("download");
    fs::create_dir_all(&download)
        .with_context(|| format!("cannot create {}", download.display()))?;
    let wheel = fetch_wheel(&download)?;
    fs::create_dir_all(&lib_dir).with_context(|| format!("cannot create {}", lib_dir.display()))?;
    extract_library(&wheel, &library)?;
    fs::remove_dir_all(&download)
        .with_context(|| format!("cannot remove {}", download.display()))?;
    ensure_link(&lib_dir, LIBRARY)?;
    eprintln!("setup: MuJoCo {VERSION} ready in {}", lib_dir.display());
    Ok(())
}

/// Uses the MuJoCo install in `dir` by linking its library into `lib_dir`.
fn link_existing(dir: &Path, lib_dir: &Path) -> Result<()> {
    let source = dir.join(LIBRARY);
    ensure!(
        source.is_file(),
        "{DIR_VAR}={} holds no {LIBRARY}: point it at the folder with MuJoCo {VERSION}'s shared \
         library (a release's lib/ or the Python package's mujoco/), or unset it to fetch the wheel",
        dir.display()
    );
    let source = source
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", source.display()))?;
    fs::create_dir_all(lib_dir).with_context(|| format!("cannot create {}", lib_dir.display()))?;
    let target = lib_dir.join(LIBRARY);
    if fs::read_link(&target).ok().as_deref() != Some(source.as_path()) {
        replace_with_symlink(&source, &target)?;
    }
    ensure_link(lib_dir, LIBRARY)
}

/// Downloads the pinned wheel with pip and checks its sha256; returns its path.
fn fetch_wheel(download: &Path) -> Result<PathBuf> {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let pip_version = Command::new(&python)
        .args(["-m", "pip", "--version"])
        .output();
    match pip_version {
        Ok(out) if out.status.success() => {}
        Ok(_) => bail!(
            "`{python} -m pip` is not available: install pip (Debian: apt install python3-pip), \
             or install MuJoCo {VERSION} yourself and set {DIR_VAR}"
        ),
        Err(err) => bail!(
            "cannot run `{python}` ({err}): install Python 3 with pip, set PYTHON to its \
             interpreter, or install MuJoCo {VERSION} yourself and set {DIR_VAR}"
        ),
    }
    // The platform and Python version are pinned, so that every machine fetches the same file
    // whatever its own interpreter, and the checksum below holds.
    let status = Command::new(&python)
        .args([
            "-m",
            "pip",
            "download",
            "--quiet",
            "--no-deps",
            "--only-binary=:all:",
        ])
        .args([
            "--platform",
            "manylinux_2_28_x86_64",
            "--python-version",
            "3.11",
        ])
        .args(["--implementation", "cp", "--abi", "cp311", "--dest"])
        .arg(download)
        .arg(format!("mujoco=={VERSION}"))
        .status()
        .with_context(|| format!("cannot run `{python} -m pip download`"))?;
    ensure!(
        status.success(),
        "pip could not download mujoco=={VERSION} ({status}): check that PyPI is reachable \
         (a proxy may need PIP_INDEX_URL), or install MuJoCo {VERSION} yourself and set {DIR_VAR}"
    );
    let wheel = download.join(WHEEL);
    ensure!(
        wheel.is_file(),
        "pip reported success but {} is missing",
        wheel.display()
    );
    let digest = sha256_file(&wheel)?;
    if digest != WHEEL_SHA256 {
        let _ = fs::remove_file(&wheel);
        bail!(
            "{} has sha256 {digest}, expected {WHEEL_SHA256}: the download is corrupt or the \
             index serves another file; it was deleted, run `cargo xtask setup` again",
            wheel.display()
        );
    }
    Ok(wheel)
}

/// Writes the wheel's shared library to `library` (through a temporary name) and checks it.
fn extract_library(wheel: &Path, library: &Path) -> Result<()> {
    let file = fs::File::open(wheel).with_context(|| format!("cannot open {}", wheel.display()))?;
    let mut archive =
        zip::ZipArchive::new(file).with_context(|| format!("{} is not a zip", wheel.display()))?;
    let mut entry = archive
        .by_name(LIBRARY_IN_WHEEL)
        .with_context(|| format!("{} holds no {LIBRARY_IN_WHEEL}", wheel.display()))?;
    let mut bytes = Vec::with_capacity(entry.size() as usize);
    entry
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {LIBRARY_IN_WHEEL} from {}", wheel.display()))?;
    let digest = hex(&Sha256::digest(&bytes));
    ensure!(
        digest == LIBRARY_SHA256,
        "{LIBRARY_IN_WHEEL} in {} has sha256 {digest}, expected {LIBRARY_SHA256}",
        wheel.display()
    );
    subdiff_files::write(library, &bytes)
        .with_context(|| format!("cannot write {}", library.display()))
}

/// Makes `lib_dir/libmujoco.so` a relative link to `lib_dir/<target>`.
fn ensure_link(lib_dir: &Path, target: &str) -> Result<()> {
    let link = lib_dir.join(LINK);
    if fs::read_link(&link).ok().as_deref() == Some(Path::new(target)) {
        return Ok(());
    }
    replace_with_symlink(Path::new(target), &link)
}

fn replace_with_symlink(target: &Path, link: &Path) -> Result<()> {
    if fs::symlink_metadata(link).is_ok() {
        fs::remove_file(link).with_context(|| format!("cannot replace {}", link.display()))?;
    }
    std::os::unix::fs::symlink(target, link)
        .with_context(|| format!("cannot link {} to {}", link.display(), target.display()))
}

fn sha256_file(path: &Path) -> Result<String> {
    let mut file =
        fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0; 1 << 16];
    loop {
        let read = file
            .read(&mut buffer)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if read == 0 {
            return Ok(hex(&hasher.finalize()));
        }
        hasher.update(&buffer[..read]);
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
