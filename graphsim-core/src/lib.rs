//! graphsim-core: linear graphs of multi-domain physical systems.
//!
//! A model ([`Model`]) is read from a TOML file ([`format`]) or built in Rust
//! ([`ModelBuilder`]); [`check`] validates it and gives a [`Graph`] with a normal (or
//! user-pinned) [`Tree`] and the fundamental cutset and circuit matrices
//! ([`FundamentalMatrices`]) that the branch-chord formulation starts from.
//!
//! This crate never links symbolica: what it knows of expressions is their syntax and
//! the names they use.

pub mod check;
pub mod diagnostic;
pub mod domain;
pub mod equations;
pub mod expr;
pub mod families;
pub mod format;
pub mod graph;
pub mod matrices;
pub mod model;
pub mod sim;
pub mod states;
pub mod tree;

pub use check::{Report, check};
pub use diagnostic::{Diagnostic, Location, Place, Severity, SourceMap};
pub use domain::{Domain, DomainRegistry, Variable, VariableKind, builtin_domains};
pub use format::{Loaded, Resolver, parse_model, parse_model_with, read_model_file, write_model};
pub use graph::{Component, Graph};
pub use matrices::{FundamentalMatrices, SignedMatrix};
pub use model::*;
pub use states::{Mode, State};
pub use tree::Tree;

/// Includes a simulator that `graphsim_codegen::Builder` generated into `OUT_DIR`:
/// `pub mod my_motor { graphsim_core::include_simulator!("my_motor"); }`.
#[macro_export]
macro_rules! include_simulator {
    ($name:literal) => {
        include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
    };
}

/// The README's Rust examples, compiled and run as doctests so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;
