//! exdem-core: a 2-D Extended Distinct Element Method engine.
//!
//! The step is a pipeline of stages, each a module with plain data in and out:
//! [`model`] (elements, groups, links, walls) → [`contact`] (cell lists, Verlet pairs) →
//! [`laws`] (interaction laws behind one trait) → [`simulation`] (leapfrog, damping, prescribed
//! motion, critical step) → [`output`] (VTK, CSV). [`case`] turns a TOML case file into a model and
//! stages; [`run`] drives the stages and writes results; [`verify`] is the verification suite.

pub mod boundary;
pub mod contact;
pub mod error;
pub mod free_field;
pub mod geom;
pub mod laws;
pub mod material;
pub mod members;
pub mod model;
pub mod output;
pub mod packing;
pub mod power;
pub mod case;
pub mod checkpoint;
pub mod run;
pub mod simulation;
pub mod statics;
pub mod threads;
pub mod verify;

pub use error::{Error, Result};
