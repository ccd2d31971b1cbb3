//! FMU states: an instance's values saved and restored (`fmi3GetFMUState`,
//! `fmi3SetFMUState`), and written as bytes and read back (`fmi3SerializeFMUState`),
//! as an importer that steps back (a co-simulation master's rollback) needs.

use super::{Failure, Instance, Outcome, Phase};
use crate::fmi::layout::METHODS;
use crate::sim::Settings;
use crate::sim::switching::SwitchCount;

/// What makes an instance's state: its phase, time, continuous states, inputs, mode,
/// parameters and co-simulation settings (not its system, variables or logger).
#[derive(Debug, Clone)]
pub struct Snapshot {
    phase: Phase,
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    mode: usize,
    parameters: Vec<f64>,
    settings: Settings,
    switches: SwitchCount,
}

/// The first bytes of a serialized state, and the version of its layout.
const MAGIC: &[u8; 8] = b"GSFMUST1";

const PHASES: [Phase; 6] = [
    Phase::Instantiated,
    Phase::Initialization,
    Phase::Event,
    Phase::ContinuousTime,
    Phase::Step,
    Phase::Terminated,
];

impl Instance {
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            phase: self.phase,
            t: self.t,
            x: self.x.clone(),
            u: self.u.clone(),
            mode: self.mode,
            parameters: self.system.parameters().to_vec(),
            settings: self.settings,
            switches: self.switches,
        }
    }

    pub fn restore(&mut self, snapshot: &Snapshot) -> Outcome {
        self.system.set_parameters(&snapshot.parameters)?;
        self.phase = snapshot.phase;
        self.t = snapshot.t;
        self.x.clone_from(&snapshot.x);
        self.u.clone_from(&snapshot.u);
        self.mode = snapshot.mode;
        self.settings = snapshot.settings;
        self.switches = snapshot.switches;
        self.point = None;
        Ok(())
    }

    /// The state as bytes, tied to this FMU by its instantiation token.
    pub fn serialize(&self, snapshot: &Snapshot) -> Vec<u8> {
        let mut bytes = MAGIC.to_vec();
        let token = self.definition.token.as_bytes();
        bytes.extend((token.len() as u64).to_le_bytes());
        bytes.extend(token);
        let phase = PHASES
            .iter()
            .position(|p| *p == snapshot.phase)
            .unwrap_or(0);
        let method = METHODS
            .iter()
            .position(|m| *m == snapshot.settings.method)
            .unwrap_or(0);
        for whole in [phase, method, snapshot.mode] {
            bytes.extend((whole as u64).to_le_bytes());
        }
        for value in [snapshot.t, snapshot.settings.rtol, snapshot.settings.atol] {
            bytes.extend(value.to_le_bytes());
        }
        for values in [&snapshot.x, &snapshot.u, &snapshot.parameters] {
            bytes.extend((values.len() as u64).to_le_bytes());
            bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        }
        bytes
    }

    /// A state from bytes [`Instance::serialize`] wrote for this FMU, checked whole.
    pub fn deserialize(&self, bytes: &[u8]) -> Outcome<Snapshot> {
        let mut reader = Reader(bytes);
        let refused = |why: &str| Failure::error(format!("the serialized state {why}"));
        if reader.take(MAGIC.len()) != Some(&MAGIC[..]) {
            return Err(refused("is not one a graphsim FMU wrote"));
        }
        let token_len = reader.whole().ok_or_else(|| refused("is cut short"))?;
        let token = reader
            .take(token_len)
            .ok_or_else(|| refused("is cut short"))?;
        if token != self.definition.token.as_bytes() {
            return Err(refused(
                "belongs to another FMU (its instantiation token differs)",
            ));
        }
        let mut wholes = [0usize; 3];
        for w in &mut wholes {
            *w = reader.whole().ok_or_else(|| refused("is cut short"))?;
        }
        let [phase, method, mode] = wholes;
        let mut reals = [0.0f64; 3];
        for r in &mut reals {
            *r = reader.real().ok_or_else(|| refused("is cut short"))?;
        }
        let [t, rtol, atol] = reals;
        let expected = [self.x.len(), self.u.len(), self.system.parameters().len()];
        let mut vectors = Vec::with_capacity(3);
        for n in expected {
            let vector = reader.reals(n).ok_or_else(|| {
                refused("does not have this FMU's numbers of states, inputs and parameters")
            })?;
            vectors.push(vector);
        }
        if !reader.0.is_empty() {
            return Err(refused("has bytes after its end"));
        }
        let (Some(phase), Some(method)) = (PHASES.get(phase), METHODS.get(method)) else {
            return Err(refused("names no phase or method this FMU has"));
        };
        let finite = std::iter::once(t)
            .chain(vectors.iter().flatten().copied())
            .all(f64::is_finite);
        if mode >= self.system.modes().len() || !finite || !(rtol > 0.0 && atol > 0.0) {
            return Err(refused(
                "holds a mode, a value or a tolerance this FMU cannot take",
            ));
        }
        let parameters = vectors.pop().unwrap_or_default();
        let u = vectors.pop().unwrap_or_default();
        let x = vectors.pop().unwrap_or_default();
        Ok(Snapshot {
            phase: *phase,
            t,
            x,
            u,
            mode,
            parameters,
            settings: Settings::new(*method, rtol, atol),
            switches: SwitchCount::default(),
        })
    }
}

/// Reads a serialized state front to back.
struct Reader<'b>(&'b [u8]);

impl<'b> Reader<'b> {
    fn take(&mut self, n: usize) -> Option<&'b [u8]> {
        let (head, rest) = self.0.split_at_checked(n)?;
        self.0 = rest;
        Some(head)
    }

    fn word(&mut self) -> Option<[u8; 8]> {
        self.take(8)?.try_into().ok()
    }

    fn whole(&mut self) -> Option<usize> {
        usize::try_from(u64::from_le_bytes(self.word()?)).ok()
    }

    fn real(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.word()?))
    }

    /// A length, which must be `n`, then that many values.
    fn reals(&mut self, n: usize) -> Option<Vec<f64>> {
        if self.whole()? != n {
            return None;
        }
        (0..n).map(|_| self.real()).collect()
    }
}
