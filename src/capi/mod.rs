//! C ABI: see `include/fbrms.h`.
