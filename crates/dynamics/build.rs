//! Gives this crate's own test, example and doctest binaries an absolute rpath to MuJoCo, for
//! those that live outside `target/<profile>/` (doctests run from a temporary folder).

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
