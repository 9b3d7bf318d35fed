//! C ABI: see `include/fbrms.h`.

pub mod install;
