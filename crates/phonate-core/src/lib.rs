//! phonate-core: the graph format, its validation, the modified-nodal-analysis
//! assembly and the implicit solver (transient and AC).
//!
//! **Architecture Invariant:** this crate names no concrete physical model. Nodes
//! (tube sections, glottis models, radiation loads) live in other crates and reach
//! the solver only through [`element::Element`] and [`spec::NodeSpec`].

pub mod ac;
pub mod circuit;
pub mod constants;
pub mod controls;
pub mod element;
pub mod error;
pub mod graph;
pub mod kernel;
pub mod harness;
pub mod netlist;
pub mod params;
pub mod spec;
pub mod transient;

pub use constants::PhysicalConstants;
pub use element::{Element, Entry, ParamEffect, ParamUpdate, Unknown};
pub use error::{Diagnostic, LoadError, SimError};
pub use graph::{FileCache, Graph, LoadOptions, LoadStats};
pub use params::{NodeInfo, NodeKind, ParamInfo, PortInfo};
pub use spec::{BuildCtx, BuildElement, Checks, FieldProblem, NodeSpec};

/// Declares a node kind once: fields, defaults, table, checks, registration and tag.
pub use phonate_derive::node;

/// Re-exported so node crates can register node kinds without naming `inventory`.
pub use inventory;
