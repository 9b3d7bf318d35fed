//! Gives the C library its versioned SONAME `libfbrms.so.N`, N = `FBRMS_ABI_VERSION` of
//! `src/capi/mod.rs` (the one place the number is written), so that programs linked against
//! it record that name (not the build path, not the unversioned `libfbrms.so`), find it
//! through their rpath or the loader's path, and are never given a library of another ABI;
//! and
//! stamps every artefact with a hash of the sources (`FBRMS_SOURCE_HASH`), so that the FMU
//! packager can refuse a `libfbrms.so` left over from other sources (`cargo run` rebuilds
//! the program but not the cdylib).

use std::path::{Path, PathBuf};

fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, files);
        } else {
            files.push(path);
        }
    }
}

/// FNV-1a over the relative paths and contents of `src/`, `Cargo.toml` and this file.
fn source_hash() -> String {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("Cargo.toml"), root.join("build.rs")];
    collect(&root.join("src"), &mut files);
    files.sort();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for file in &files {
        let name = file.strip_prefix(&root).unwrap_or(file).to_string_lossy().into_owned();
        let content = std::fs::read(file).unwrap_or_default();
        for byte in name.as_bytes().iter().chain([0u8].iter()).chain(content.iter()) {
            hash ^= u64::from(*byte);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{hash:016x}")
}

/// `FBRMS_ABI_VERSION` as written in `src/capi/mod.rs` (`pub const FBRMS_ABI_VERSION: u32 = N;`).
fn abi_version(root: &Path) -> u32 {
    let path = root.join("src/capi/mod.rs");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .find_map(|line| line.trim().strip_prefix("pub const FBRMS_ABI_VERSION: u32 = ")?.strip_suffix(';')?.parse().ok())
        .unwrap_or_else(|| panic!("{} has no line `pub const FBRMS_ABI_VERSION: u32 = N;`", path.display()))
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libfbrms.so.{}", abi_version(&root));
    }
    println!("cargo:rustc-env=FBRMS_SOURCE_HASH={}", source_hash());
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=src");
}
