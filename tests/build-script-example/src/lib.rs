//! A user's crate with generated simulators: each is one line.

graphsim_core::include_simulator!(
    /// A DC motor, electrical and rotational domains coupled by a transformer
    /// (u = K ω, τ = K i).
    pub mod dc_motor
);

graphsim_core::include_simulator!(
    /// The DC motor (included from its own file) through a gear onto a loaded drum.
    pub mod winch
);

graphsim_core::include_simulator!(
    /// An RC circuit whose parameters, input, outputs, nodes and edges are named by Rust
    /// keywords.
    pub mod keywords
);

graphsim_core::include_simulator!(
    /// An RC ladder of 300 stages, built in Rust and generated without a model file.
    pub mod rc_ladder = "rc_ladder_300"
);

graphsim_core::include_simulator!(
    /// Ten bodies in a chain, the first one's mass growing with its speed (20 states).
    pub mod varying_mass_chain
);

graphsim_core::include_simulator!(
    /// Two torsional stages instanced from one component file (`models/components`):
    /// its parameters are the fields `first__I`, `second__c`, ...
    pub mod two_disks
);

graphsim_core::include_simulator!(
    /// The same two stages written flat, to compare with.
    pub mod two_disks_flat
);
