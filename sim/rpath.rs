//! Build script shared by every package that links MuJoCo into a binary or a test: it records
//! the set-up's library folder as an rpath, so `cargo run`, `cargo test` and the bare binary
//! find `libmujoco.so` without `LD_LIBRARY_PATH`.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
