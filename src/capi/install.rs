//! Installation of the C library into a prefix: `lib/libfbrms.so.N` (N = `FBRMS_ABI_VERSION`,
//! the library's SONAME) with the link `lib/libfbrms.so -> libfbrms.so.N` that `-lfbrms`
//! finds, `lib/libfbrms.a`, `include/fbrms.h` and `lib/pkgconfig/fbrms.pc`, so that
//! `cc app.c $(pkg-config --cflags --libs fbrms)` works with `PKG_CONFIG_PATH=PREFIX/lib/pkgconfig`.
//! A `libfbrms.so.M` of another ABI already there is left for the programs built against it.

use std::fs;
use std::path::Path;

use crate::error::{Error, Result};

/// The header of this build (the committed one is checked against the source by a test).
const HEADER: &str = include_str!("../../include/fbrms.h");

/// Libraries the static archive needs from the system (Rust's std on glibc), for `--static`.
const STATIC_DEPS: &str = "-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc";

/// Installs under `prefix`, taking the libraries from next to the running executable
/// (`target/release/` for `cargo run --release -- install --prefix DIR`).
pub fn install(prefix: &Path) -> Result<()> {
    let exe = std::env::current_exe()?;
    let dir = exe.parent().ok_or_else(|| Error::Io(format!("{} has no parent directory", exe.display())))?;
    install_from(dir, prefix)
}

/// The shared library's SONAME, `libfbrms.so.N`: the file programs load at run time.
pub fn soname() -> String {
    format!("libfbrms.so.{}", super::FBRMS_ABI_VERSION)
}

/// Installs the libraries found in `lib_dir` (built by `cargo build --release`) under `prefix`.
pub fn install_from(lib_dir: &Path, prefix: &Path) -> Result<()> {
    let libs = ["libfbrms.so", "libfbrms.a"];
    for lib in libs {
        if !lib_dir.join(lib).is_file() {
            return Err(Error::Io(format!(
                "{} not found in {}: build the library first with `cargo build --release`",
                lib,
                lib_dir.display()
            )));
        }
    }
    // Checked before anything is written, so that a refused prefix is left untouched.
    if prefix.to_string_lossy().chars().any(char::is_whitespace) {
        return Err(Error::Io(format!("prefix `{}` contains white space, which pkg-config files cannot hold", prefix.display())));
    }
    let lib_out = prefix.join("lib");
    let pkgconfig = lib_out.join("pkgconfig");
    let include = prefix.join("include");
    for dir in [&lib_out, &pkgconfig, &include] {
        fs::create_dir_all(dir).map_err(|e| Error::Io(format!("cannot create {}: {e}", dir.display())))?;
    }
    let soname = soname();
    for (lib, installed) in [("libfbrms.so", soname.as_str()), ("libfbrms.a", "libfbrms.a")] {
        let target = lib_out.join(installed);
        // Replace rather than overwrite in place: a running program may have the old .so mapped.
        let _ = fs::remove_file(&target);
        fs::copy(lib_dir.join(lib), &target).map_err(|e| Error::Io(format!("cannot copy {lib} to {}: {e}", target.display())))?;
    }
    // The link-time name: a relative link, so that the prefix can be moved. It replaces the
    // unversioned library an installation before the versioned SONAME put there.
    let link = lib_out.join("libfbrms.so");
    let _ = fs::remove_file(&link);
    std::os::unix::fs::symlink(&soname, &link).map_err(|e| Error::Io(format!("cannot link {} to {soname}: {e}", link.display())))?;
    fs::write(include.join("fbrms.h"), HEADER)?;
    let prefix = fs::canonicalize(prefix)?;
    let prefix = prefix.to_str().ok_or_else(|| Error::Io(format!("prefix {} is not UTF-8", prefix.display())))?;
    if prefix.chars().any(char::is_whitespace) {
        return Err(Error::Io(format!("prefix `{prefix}` contains white space, which pkg-config files cannot hold")));
    }
    fs::write(pkgconfig.join("fbrms.pc"), pkg_config_file(prefix))?;
    Ok(())
}

/// The pkg-config description for an installation at the absolute path `prefix`.
pub fn pkg_config_file(prefix: &str) -> String {
    format!(
        "prefix={prefix}\n\
         libdir=${{prefix}}/lib\n\
         includedir=${{prefix}}/include\n\
         \n\
         Name: fbrms\n\
         Description: Flexible-base redundant manipulator: physics, null-space reaction control, simulation (C API)\n\
         Version: {version}\n\
         Cflags: -I${{includedir}}\n\
         Libs: -L${{libdir}} -Wl,-rpath,${{libdir}} -lfbrms\n\
         Libs.private: {STATIC_DEPS}\n",
        version = env!("CARGO_PKG_VERSION"),
    )
}
