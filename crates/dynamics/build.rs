//! Lets every process that cargo runs (tests, doctests, examples, `cargo run`) of this crate
//! and of the crates that depend on it find MuJoCo's shared library.
//!
//! Cargo puts the native search paths of build scripts on the dynamic library path of what it
//! runs, but only those inside the target directory; `.mujoco/lib` is not. So this links the
//! library files into `OUT_DIR` and declares that folder. (Binaries started directly find the
//! library through the `$ORIGIN`-relative rpath of `.cargo/config.toml`.)

use std::path::Path;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    // Without it, mujoco-rs's own build script stops with its explanation.
    let Some(source) = std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") else {
        return;
    };
    let source = Path::new(&source);
    println!("cargo::rerun-if-changed={}", source.display());
    let out = Path::new(&std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("mujoco");
    std::fs::create_dir_all(&out).expect("OUT_DIR is writable");
    let Ok(entries) = std::fs::read_dir(source) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        if !name.to_string_lossy().starts_with("libmujoco.so") {
            continue;
        }
        let Ok(target) = entry.path().canonicalize() else {
            continue;
        };
        let link = out.join(&name);
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&target, &link).expect("OUT_DIR accepts symlinks");
    }
    println!("cargo::rustc-link-search=native={}", out.display());
}
