//! A user's crate with a generated simulator: a DC motor, electrical and rotational
//! domains coupled by a transformer (u = K ω, τ = K i).

// Statements keep the tape's order (bit-identical to the interpreted path).
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod dc_motor {
    graphsim_core::include_simulator!("dc_motor");
}

/// An RC ladder of 300 stages, generated from the model file the build script wrote.
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod rc_ladder {
    graphsim_core::include_simulator!("rc_ladder_300");
}

/// Ten bodies in a chain, the first one's mass growing with its speed (20 states).
#[allow(clippy::assign_op_pattern, clippy::single_match)]
pub mod varying_mass_chain {
    graphsim_core::include_simulator!("varying_mass_chain");
}
