//! FMI 2.0 co-simulation layer (Reference-FMU style): the physics knows nothing of FMI, and
//! one generic layer serves every kind of FMU (closed loop, controller), which differ only
//! in their variable tables and model adapters. One binary serves every kind and arm size:
//! `fmi2Instantiate` learns them from the FMU's `resources/`.
//!
//! - [`kind`]: the kinds; [`signals`]: every input and output value in one flat record;
//! - [`adapter`]: parameters, and each kind's running model behind one trait;
//! - [`variables`], [`rows`], [`tables`]: what a variable is, the shared row groups, and
//!   each kind's table made of them;
//! - [`interface`]: a kind's table, start values, description and GUID, built from the
//!   resources and cached; [`resources`]: the resources file and the location URI;
//! - [`description`]: `modelDescription.xml` and the GUID generated from a table;
//! - [`instance`]: the FMI state machine; [`saved_state`]: serialized FMU states;
//! - [`exports`]: the `fmi2*` C functions; [`package`]: building the `.fmu` files.

pub mod adapter;
pub mod description;
pub mod exports;
pub mod ffi;
pub mod instance;
pub mod interface;
pub mod kind;
pub mod logging;
pub mod package;
pub mod resources;
pub mod rows;
pub mod saved_state;
pub mod signals;
pub mod tables;
pub mod variables;
