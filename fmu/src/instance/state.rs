//! The FMU state: what `GetFMUstate` saves and `SetFMUstate` restores ([`FmuState`]: the
//! solver's `fdem::State` and the FMU's own [`Dynamic`]), its bytes (a header, the model's
//! fingerprint, bincode), and the instance's side of saving and restoring.

use super::phase::{Refusal, Res};
use super::specimen::Dynamic;
use super::Instance;
use fdem::{Solver, State};

/// An FMU state (`fmi2FMUstate` / `fmi3FMUState` point at one of these).
#[derive(Debug, Clone)]
pub struct FmuState {
    fingerprint: u64,
    dynamic: Dynamic,
    solver: State,
}

/// First bytes of a serialised FMU state.
const STATE_MAGIC: &[u8; 8] = b"FDEMFMU1";

impl FmuState {
    /// Bytes: magic, the model fingerprint (u64 LE), then bincode of (Dynamic, State).
    pub fn serialize(&self) -> Res<Vec<u8>> {
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&self.fingerprint.to_le_bytes());
        bincode::serialize_into(&mut out, &(&self.dynamic, &self.solver))
            .map_err(|e| Refusal::error(format!("cannot serialise the FMU state: {e}")))?;
        Ok(out)
    }

    pub fn serialized_size(&self) -> Res<usize> {
        let body = bincode::serialized_size(&(&self.dynamic, &self.solver))
            .map_err(|e| Refusal::error(format!("cannot size the FMU state: {e}")))?;
        Ok(STATE_MAGIC.len() + 8 + body as usize)
    }

    pub fn deserialize(bytes: &[u8]) -> Res<FmuState> {
        if bytes.len() < 16 || &bytes[..8] != STATE_MAGIC {
            return Err(Refusal::error(format!(
                "not a serialised FdemSpecimen FMU state ({} bytes, no FDEMFMU1 header)",
                bytes.len()
            )));
        }
        let mut fp = [0u8; 8];
        fp.copy_from_slice(&bytes[8..16]);
        let (dynamic, solver): (Dynamic, State) = bincode::deserialize(&bytes[16..])
            .map_err(|e| Refusal::error(format!("corrupt serialised FMU state: {e}")))?;
        Ok(FmuState {
            fingerprint: u64::from_le_bytes(fp),
            dynamic,
            solver,
        })
    }

    /// simulated time of the state [s]
    pub fn time(&self) -> f64 {
        self.solver.time
    }
}

/// A fingerprint of a model, so that a state is only restored into the model it came from.
fn model_fingerprint(solver: &Solver) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    mix(solver.n_triangles() as u64);
    mix(solver.n_joints() as u64);
    mix(solver.n_nodes() as u64);
    mix(solver.dt().to_bits());
    let m = solver.model();
    mix(m.width.to_bits());
    mix(m.height.to_bits());
    h
}

impl Instance {
    pub fn get_state(&mut self) -> Res<FmuState> {
        let r = self.running.as_ref().ok_or_else(|| {
            Refusal::error("no FMU state before the model exists (after EnterInitializationMode)")
        })?;
        let mut dynamic = r.dynamic.clone();
        dynamic.platen_velocity = self.platen_velocity;
        dynamic.platen_friction = self.platen_friction;
        dynamic.confining_pressure = self.confining_pressure;
        Ok(FmuState {
            fingerprint: model_fingerprint(&r.solver),
            dynamic,
            solver: r.solver.state().clone(),
        })
    }

    /// Overwrite `into` with the current state, reusing its allocations.
    pub fn get_state_into(&mut self, into: &mut FmuState) -> Res {
        let r = self.running.as_ref().ok_or_else(|| {
            Refusal::error("no FMU state before the model exists (after EnterInitializationMode)")
        })?;
        into.fingerprint = model_fingerprint(&r.solver);
        into.dynamic.clone_from(&r.dynamic);
        into.dynamic.platen_velocity = self.platen_velocity;
        into.dynamic.platen_friction = self.platen_friction;
        into.dynamic.confining_pressure = self.confining_pressure;
        into.solver.clone_from(r.solver.state());
        Ok(())
    }

    /// Put the solver, the FMU's own dynamic values and the inputs back as `s` has them
    /// (the model built first if need be); refused for a state of another model.
    pub(super) fn restore_state(&mut self, s: &FmuState) -> Res {
        self.ensure_running()?;
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error("no model"))?;
        let fp = model_fingerprint(&r.solver);
        if s.fingerprint != fp {
            return Err(Refusal::error(format!(
                "the FMU state was taken from another model (fingerprint {:016x}, this model {fp:016x}): \
                 set the same case and element_size",
                s.fingerprint
            )));
        }
        r.solver
            .set_state(s.solver.clone())
            .map_err(|e| Refusal::error(e.to_string()))?;
        r.dynamic.clone_from(&s.dynamic);
        r.outputs = None;
        r.cannot_continue = false;
        r.last_successful_time = r.solver.time();
        self.platen_velocity = s.dynamic.platen_velocity;
        self.platen_friction = s.dynamic.platen_friction;
        self.confining_pressure = s.dynamic.confining_pressure;
        Ok(())
    }
}
