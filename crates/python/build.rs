//! The installed extension sits in `site-packages/subdiff/`, the `mujoco` package's library in
//! `site-packages/mujoco/`: an rpath to it lets `subdiff` load MuJoCo even when `mujoco` has
//! not been imported first (when it has, the loader reuses the library already mapped, by its
//! soname, so both packages share one MuJoCo).

fn main() {
    println!("cargo::rustc-cdylib-link-arg=-Wl,-rpath,$ORIGIN/../mujoco");
}
