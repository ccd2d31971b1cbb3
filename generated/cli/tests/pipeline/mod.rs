//! The whole-pipeline fuzzer's parts: the generator, its mutations, and the runner.

pub mod component;
pub mod model;
pub mod mutate;
pub mod rng;
pub mod run;
