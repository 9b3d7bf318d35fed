//! The committed `include/fbrms.h` must be what cbindgen generates from `src/capi` now.
//! `FBRMS_BLESS=1` rewrites it instead of failing.

use std::path::Path;

fn generate() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("cbindgen.toml parses");
    // Only src/capi: the cdylib's fmi2* exports belong to FMI's headers, not ours.
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(root.join("src/capi/mod.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut text = Vec::new();
    bindings.write(&mut text);
    String::from_utf8(text).expect("header is UTF-8")
}

#[test]
fn committed_header_is_current() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/fbrms.h");
    let fresh = generate();
    if std::env::var_os("FBRMS_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &fresh).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/fbrms.h is stale: regenerate it with `FBRMS_BLESS=1 cargo test --release --test capi_header`"
    );
}

#[test]
fn header_declares_only_the_fbrms_api_with_version_macros() {
    let header = generate();
    for needle in [
        "#define FBRMS_VERSION_MAJOR",
        "#define FBRMS_MAX_ARM_LINKS 6",
        "#define FBRMS_LAW_LQR 3",
        "extern \"C\"",
        "typedef struct FbrmsModel FbrmsModel;",
        "FBRMS_STATUS_OK = 0",
        "FbrmsStatus fbrms_model_mass_matrix(",
    ] {
        assert!(header.contains(needle), "header lacks `{needle}`");
    }
    assert!(!header.contains("fmi2"), "the header must not declare the FMU's functions");
    let version = format!(
        "{}.{}.{}",
        env!("CARGO_PKG_VERSION_MAJOR"),
        env!("CARGO_PKG_VERSION_MINOR"),
        env!("CARGO_PKG_VERSION_PATCH")
    );
    assert!(header.contains(&format!("#define FBRMS_VERSION_STRING \"{version}\"")), "version macros disagree with Cargo.toml ({version})");
    assert_eq!(fbrms::capi::FBRMS_VERSION_STRING, version);
    assert_eq!(
        (fbrms::capi::FBRMS_VERSION_MAJOR, fbrms::capi::FBRMS_VERSION_MINOR, fbrms::capi::FBRMS_VERSION_PATCH),
        (
            env!("CARGO_PKG_VERSION_MAJOR").parse().unwrap(),
            env!("CARGO_PKG_VERSION_MINOR").parse().unwrap(),
            env!("CARGO_PKG_VERSION_PATCH").parse().unwrap()
        )
    );
}
