//! FMI 2.0 co-simulation layer (Reference-FMU style): the physics knows nothing of FMI.
//!
//! - [`adapter`]: parameters, inputs and the `Simulation<3, Reference>` they build;
//! - [`variables`]: the one table of variables, source of every other artefact;
//! - [`description`]: `modelDescription.xml` and the GUID generated from the table;
//! - [`instance`]: the FMI state machine; [`saved_state`]: serialized FMU states;
//! - [`exports`]: the `fmi2*` C functions; [`package`]: building `FBRMS.fmu`.

pub mod adapter;
pub mod description;
pub mod exports;
pub mod ffi;
pub mod instance;
pub mod logging;
pub mod package;
pub mod saved_state;
pub mod variables;
