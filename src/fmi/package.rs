//! Packaging of `FBRMS.fmu`. (Interim signature: the FMU work replaces this body.)

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Builds `out_dir/FBRMS.fmu` from the crate's cdylib found next to the running executable.
pub fn build_fmu(out_dir: &Path) -> Result<PathBuf> {
    Err(Error::Io(format!("FMU packaging is not implemented yet (asked for {})", out_dir.display())))
}
