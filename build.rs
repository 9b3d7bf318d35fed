//! Gives the C library a SONAME, so that programs linked against `libfbrms.so` record that
//! name (and not the build path) and find it through their rpath or the loader's path.

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libfbrms.so");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
