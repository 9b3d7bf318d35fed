//! The FMU's `resources/fbrms.json`: which kind it is, the run parameters it was built
//! from and the start law when not the default, written by the packager and read by `fmi2Instantiate` through the resource
//! location the master passes (a `file://` URI). One binary thus serves every kind and size.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::params::AnyRunParams;

use super::kind::Kind;

/// The file's name inside `resources/`.
pub const RESOURCE_FILE: &str = "fbrms.json";
/// Its format version: a binary refuses a file of another version.
pub const RESOURCE_FORMAT: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResourceFile {
    pub format: u32,
    pub kind: Kind,
    /// The run's parameters, planar or spatial (the `model` key says which).
    pub params: AnyRunParams,
    /// The start value of the law parameter `controller`, when not the default one (see
    /// [`super::interface::Interface::with_law`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<Law>,
}

impl ResourceFile {
    pub fn new(kind: Kind, params: impl Into<AnyRunParams>) -> Self {
        ResourceFile { format: RESOURCE_FORMAT, kind, params: params.into(), law: None }
    }

    pub fn with_law(kind: Kind, params: impl Into<AnyRunParams>, law: Option<Law>) -> Self {
        ResourceFile { law, ..ResourceFile::new(kind, params) }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data always serializes")
    }

    pub fn from_json(bytes: &[u8]) -> Result<Self> {
        let file: ResourceFile = serde_json::from_slice(bytes)?;
        if file.format != RESOURCE_FORMAT {
            return Err(Error::InvalidParameter { name: "format".into(), reason: format!("resources of format {}, this binary reads format {RESOURCE_FORMAT}", file.format) });
        }
        Ok(file)
    }
}

fn hex_digit(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// Decodes `%XX` escapes; `None` for a malformed one.
fn percent_decode(text: &str) -> Option<Vec<u8>> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hi = hex_digit(*bytes.get(i + 1)?)?;
            let lo = hex_digit(*bytes.get(i + 2)?)?;
            out.push(hi << 4 | lo);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(out)
}

/// The local directory a resource location names: `file:///abs/path`, `file://localhost/abs/path`
/// or `file:/abs/path`, percent-encoded or not, with or without a trailing slash; a bare
/// absolute path is accepted too. `None` for anything else (another scheme or host, a
/// relative path, a malformed escape, a NUL).
pub fn directory_of(location: &str) -> Option<PathBuf> {
    let path = if let Some(rest) = location.strip_prefix("file://") {
        // An authority: empty or localhost; the path starts at the next slash.
        let slash = rest.find('/')?;
        let host = &rest[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        &rest[slash..]
    } else if let Some(rest) = location.strip_prefix("file:") {
        rest
    } else {
        location
    };
    if !path.starts_with('/') {
        return None;
    }
    let bytes = percent_decode(path)?;
    if bytes.contains(&0) {
        return None;
    }
    #[cfg(unix)]
    let path = {
        use std::os::unix::ffi::OsStringExt;
        PathBuf::from(std::ffi::OsString::from_vec(bytes))
    };
    #[cfg(not(unix))]
    let path = PathBuf::from(String::from_utf8(bytes).ok()?);
    Some(path)
}
