//! Installation of the C library into a prefix. (Interim signature: the C ABI work replaces this body.)

use std::path::Path;

use crate::error::{Error, Result};

/// Installs `lib/libfbrms.so`, `lib/libfbrms.a`, `include/fbrms.h` and
/// `lib/pkgconfig/fbrms.pc` under `prefix`, taking the libraries from next to the running executable.
pub fn install(prefix: &Path) -> Result<()> {
    Err(Error::Io(format!("installation is not implemented yet (asked for {})", prefix.display())))
}
