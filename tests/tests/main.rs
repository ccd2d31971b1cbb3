//! The workspace's end-to-end tests, one module per subject, in one test binary: each
//! binary links the whole workspace with symbolica at opt-level 0 (about 125 MB), so one
//! instead of fifteen saves CI over a gigabyte of disk and a dozen links.

mod characteristic;
mod common;
mod compiled_tapes;
mod components;
mod drawings;
mod driveline;
mod embedding;
mod input_slopes;
mod layering;
mod linearize;
mod lossless_energy;
mod paper_reproduction;
mod sensitivities;
mod step_samples;
mod stiff;
mod structure_agrees_with_derivation;
mod tables;
mod torque_converter_spec;
