//! `install_from` lays out a prefix that pkg-config and a C compiler can use. (run.sh also
//! installs through the CLI and compiles and runs a program with pkg-config.)

use std::fs;
use std::path::PathBuf;

use fbrms::capi::install::{install_from, pkg_config_file, soname};
use fbrms::capi::FBRMS_ABI_VERSION;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fbrms-capi-install-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn installs_libraries_header_and_pkg_config_file() {
    let build = scratch("build");
    // Stand-ins for the built libraries: install must copy them byte for byte.
    fs::write(build.join("libfbrms.so"), b"shared object bytes").unwrap();
    fs::write(build.join("libfbrms.a"), b"archive bytes").unwrap();
    let prefix = scratch("prefix").join("nested/usr");
    install_from(&build, &prefix).unwrap();

    // The library under its SONAME, and the unversioned name `-lfbrms` finds a relative link to it.
    assert_eq!(soname(), format!("libfbrms.so.{FBRMS_ABI_VERSION}"));
    let lib = prefix.join("lib");
    assert!(fs::symlink_metadata(lib.join(soname())).unwrap().file_type().is_file());
    assert_eq!(fs::read(lib.join(soname())).unwrap(), b"shared object bytes");
    assert_eq!(fs::read_link(lib.join("libfbrms.so")).unwrap(), PathBuf::from(soname()));
    assert_eq!(fs::read(prefix.join("lib/libfbrms.a")).unwrap(), b"archive bytes");
    let header = fs::read_to_string(prefix.join("include/fbrms.h")).unwrap();
    let committed = fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/fbrms.h")).unwrap();
    assert_eq!(header, committed);

    let pc = fs::read_to_string(prefix.join("lib/pkgconfig/fbrms.pc")).unwrap();
    let absolute = fs::canonicalize(&prefix).unwrap();
    assert!(pc.starts_with(&format!("prefix={}\n", absolute.display())), "{pc}");
    assert!(pc.contains(&format!("Version: {}\n", env!("CARGO_PKG_VERSION"))));
    assert!(pc.contains("Cflags: -I${includedir}\n"));
    assert!(pc.contains("Libs: -L${libdir} -Wl,-rpath,${libdir} -lfbrms\n"));
    assert!(pc.contains("Libs.private: ") && pc.contains("-lpthread"));

    // Installing again over an existing prefix replaces the files and the link, and leaves a
    // library of another ABI to the programs built against it.
    fs::write(build.join("libfbrms.so"), b"newer").unwrap();
    let other_abi = lib.join(format!("libfbrms.so.{}", FBRMS_ABI_VERSION + 1));
    fs::write(&other_abi, b"another ABI").unwrap();
    install_from(&build, &prefix).unwrap();
    assert_eq!(fs::read(lib.join(soname())).unwrap(), b"newer");
    assert_eq!(fs::read(lib.join("libfbrms.so")).unwrap(), b"newer");
    assert_eq!(fs::read(&other_abi).unwrap(), b"another ABI");
}

#[test]
fn replaces_an_unversioned_library_of_an_older_install_by_the_link() {
    let build = scratch("build-old");
    fs::write(build.join("libfbrms.so"), b"versioned").unwrap();
    fs::write(build.join("libfbrms.a"), b"archive").unwrap();
    let prefix = scratch("prefix-old");
    fs::create_dir_all(prefix.join("lib")).unwrap();
    fs::write(prefix.join("lib/libfbrms.so"), b"unversioned, before the SONAME had a number").unwrap();
    install_from(&build, &prefix).unwrap();
    assert_eq!(fs::read_link(prefix.join("lib/libfbrms.so")).unwrap(), PathBuf::from(soname()));
    assert_eq!(fs::read(prefix.join("lib/libfbrms.so")).unwrap(), b"versioned");
}

#[test]
fn refuses_without_built_libraries_or_with_a_spaced_prefix() {
    let build = scratch("empty");
    let err = install_from(&build, &scratch("p1")).unwrap_err().to_string();
    assert!(err.contains("libfbrms.so not found") && err.contains("cargo build --release"), "{err}");

    fs::write(build.join("libfbrms.so"), b"x").unwrap();
    let err = install_from(&build, &scratch("p2")).unwrap_err().to_string();
    assert!(err.contains("libfbrms.a not found"), "{err}");

    fs::write(build.join("libfbrms.a"), b"x").unwrap();
    let spaced = scratch("p3").join("with space");
    let err = install_from(&build, &spaced).unwrap_err().to_string();
    assert!(err.contains("white space"), "{err}");
    assert!(!spaced.exists(), "a refused prefix is left untouched");
}

#[test]
fn pkg_config_variables_are_relative_to_the_prefix() {
    let pc = pkg_config_file("/opt/fbrms");
    let lines: Vec<&str> = pc.lines().collect();
    assert_eq!(&lines[..3], ["prefix=/opt/fbrms", "libdir=${prefix}/lib", "includedir=${prefix}/include"]);
}
