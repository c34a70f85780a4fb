//! The model's values as the FMI calls see them: each value reference's variable and type
//! checked against the table (`vars`), the parameters and inputs set (all checked before
//! any is applied, each only in the phases its causality allows), and the values got,
//! the outputs computed lazily once per communication point.

use super::phase::{mask, Phase, Refusal, Res};
use super::specimen::Outputs;
use super::Instance;
use crate::vars::{self, vr, Type};
use std::ffi::CString;

impl Instance {
    fn var(&self, vr: u32, ty: Type) -> Res<&'static vars::Var> {
        match vars::find(vr) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => Err(Refusal::error(format!(
                "value reference {vr} is {} of type {:?}, not {ty:?}",
                v.name, v.ty
            ))),
            None => Err(Refusal::error(format!(
                "unknown value reference {vr} ({ty:?})"
            ))),
        }
    }

    fn check_settable(&self, function: &str, v: &vars::Var) -> Res {
        use vars::Causality::*;
        let allowed = match v.causality {
            Parameter => mask::SET_PARAMETER,
            Input => mask::SET_INPUT,
            Output | Independent => {
                return Err(Refusal::error(format!(
                    "{function}: {} is an {} and cannot be set",
                    v.name,
                    if v.causality == Output {
                        "output"
                    } else {
                        "independent variable"
                    }
                )))
            }
        };
        if !self.phase.is_in(allowed) {
            return Err(Refusal::error(format!(
                "{function}: illegal call sequence: {} ({:?}) cannot be set in the {:?} state",
                v.name, v.causality, self.phase
            )));
        }
        Ok(())
    }

    /// Set Real (Float64) values. All values are checked before any is applied.
    pub fn set_real(&mut self, function: &str, vrs: &[u32], values: &[f64]) -> Res {
        let mut checked = Vec::with_capacity(vrs.len());
        for (&r, &x) in vrs.iter().zip(values) {
            let v = self.var(r, Type::Real)?;
            self.check_settable(function, v)?;
            let ok = x.is_finite() && v.min.is_none_or(|m| x >= m);
            if !ok {
                return Err(Refusal::error(format!(
                    "{function}: {} = {x} refused: it must be finite{}; nothing was changed",
                    v.name,
                    v.min.map(|m| format!(" and >= {m}")).unwrap_or_default()
                )));
            }
            checked.push((r, x));
        }
        for (r, x) in checked {
            match r {
                vr::PLATEN_VELOCITY => self.platen_velocity = x,
                vr::PLATEN_FRICTION => self.platen_friction = x,
                vr::CONFINING_PRESSURE => self.confining_pressure = Some(x),
                vr::ELEMENT_SIZE => self.params.element_size = x,
                vr::FIELD_INTERVAL => self.params.field_interval = x,
                _ => unreachable_vr(r)?,
            }
            if vars::find(r).is_some_and(|v| v.causality == vars::Causality::Parameter) {
                self.parameters_changed();
            }
        }
        Ok(())
    }

    pub fn set_integer(&mut self, function: &str, vrs: &[u32], values: &[i32]) -> Res {
        let mut checked = Vec::with_capacity(vrs.len());
        for (&r, &x) in vrs.iter().zip(values) {
            let v = self.var(r, Type::Integer)?;
            self.check_settable(function, v)?;
            if v.min.is_some_and(|m| (x as f64) < m) {
                return Err(Refusal::error(format!(
                    "{function}: {} = {x} refused: it must be >= {}; nothing was changed",
                    v.name,
                    v.min.unwrap_or(0.0)
                )));
            }
            checked.push((r, x));
        }
        for (r, x) in checked {
            match r {
                vr::THREADS => {
                    self.params.threads = x;
                    self.parameters_changed();
                }
                vr::MESH_SEED => {
                    self.params.mesh_seed = x;
                    self.parameters_changed();
                }
                // the model does not depend on it: no rebuild
                vr::MAX_SUBSTEPS => self.params.max_substeps = x,
                _ => unreachable_vr(r)?,
            }
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, function: &str, vrs: &[u32], values: &[bool]) -> Res {
        for &r in vrs {
            let v = self.var(r, Type::Boolean)?;
            self.check_settable(function, v)?;
        }
        for (&r, &x) in vrs.iter().zip(values) {
            match r {
                // the model does not depend on it: no rebuild
                vr::OVERWRITE => self.params.overwrite = x,
                _ => unreachable_vr(r)?,
            }
        }
        Ok(())
    }

    pub fn set_string(&mut self, function: &str, vrs: &[u32], values: &[String]) -> Res {
        for &r in vrs {
            let v = self.var(r, Type::String)?;
            self.check_settable(function, v)?;
        }
        for (&r, x) in vrs.iter().zip(values) {
            match r {
                vr::CASE => {
                    if x.trim().is_empty() {
                        return Err(Refusal::error(format!(
                            "{function}: case = \"\" refused: name a shipped case or a case file"
                        )));
                    }
                    self.params.case = x.clone()
                }
                vr::OUTPUT_DIR => self.params.output_dir = x.clone(),
                _ => unreachable_vr(r)?,
            }
            self.parameters_changed();
        }
        Ok(())
    }

    /// A parameter set in Initialization Mode after the model was built: build again.
    fn parameters_changed(&mut self) {
        if self.phase == Phase::Initialization {
            if let Some(r) = self.running.take() {
                drop(r);
            }
        }
    }

    fn outputs(&mut self) -> Res<Outputs> {
        self.ensure_running()?;
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error("no model"))?;
        if let Some(o) = r.outputs {
            return Ok(o);
        }
        let solver = &r.solver;
        let o = r.pool.install(|| Outputs {
            obs: solver.observables(),
            energies: solver.energies(),
        });
        r.outputs = Some(o);
        Ok(o)
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Res {
        let need_outputs = vrs
            .iter()
            .any(|&r| vars::find(r).is_some_and(|v| v.causality == vars::Causality::Output));
        let out = if need_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Real)?;
            let peak = || {
                self.running
                    .as_ref()
                    .map_or(0.0, |r| r.dynamic.peak_axial_stress.max(0.0))
            };
            // the input as set, else the pressure the solver holds (the case's), else 0
            let confining = || {
                self.confining_pressure
                    .or_else(|| {
                        self.running
                            .as_ref()
                            .map(|r| r.solver.state().confining_pressure)
                    })
                    .unwrap_or(0.0)
            };
            *slot = match (r, out) {
                (vr::TIME, _) => self.time(),
                (vr::PLATEN_VELOCITY, _) => self.platen_velocity,
                (vr::PLATEN_FRICTION, _) => self.platen_friction,
                (vr::CONFINING_PRESSURE, _) => confining(),
                (vr::ELEMENT_SIZE, _) => self.params.element_size,
                (vr::FIELD_INTERVAL, _) => self.params.field_interval,
                (vr::PEAK_AXIAL_STRESS, _) => peak(),
                (_, Some(o)) => match r {
                    vr::AXIAL_FORCE => o.obs.axial_force,
                    vr::AXIAL_STRESS => o.obs.axial_stress,
                    vr::AXIAL_STRAIN => o.obs.axial_strain,
                    vr::PLATEN_DISPLACEMENT => o.obs.platen_displacement,
                    vr::CRACK_LENGTH_TENSILE => o.obs.crack_length.tensile,
                    vr::CRACK_LENGTH_SHEAR => o.obs.crack_length.shear,
                    vr::KINETIC_ENERGY => o.energies.kinetic,
                    vr::FRACTURE_ENERGY => o.energies.fracture,
                    vr::LATERAL_STRAIN => o.obs.lateral_strain,
                    vr::VOLUMETRIC_STRAIN => o.obs.volumetric_strain,
                    vr::DEVIATORIC_STRESS => o.obs.deviatoric_stress,
                    vr::CONFINING_PRESSURE_HELD => o.obs.confining_pressure,
                    _ => unreachable_vr(r)?,
                },
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Res {
        let need_outputs = vrs
            .iter()
            .any(|&r| ![vr::THREADS, vr::MAX_SUBSTEPS, vr::MESH_SEED].contains(&r));
        let out = if need_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        let clamp = |n: usize| i32::try_from(n).unwrap_or(i32::MAX);
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Integer)?;
            *slot = match (r, out) {
                (vr::THREADS, _) => self.params.threads,
                (vr::MAX_SUBSTEPS, _) => self.params.max_substeps,
                (vr::MESH_SEED, _) => self.params.mesh_seed,
                (_, Some(o)) => match r {
                    vr::BROKEN_JOINTS_TENSILE => clamp(o.obs.broken.tensile),
                    vr::BROKEN_JOINTS_SHEAR => clamp(o.obs.broken.shear),
                    vr::BROKEN_JOINTS_MIXED => clamp(o.obs.broken.mixed),
                    vr::DAMAGED_JOINTS => clamp(o.obs.damaged_joints),
                    vr::FRAGMENTS => clamp(o.obs.fragments),
                    _ => unreachable_vr(r)?,
                },
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Res {
        if vrs.contains(&vr::FAILED) {
            self.ensure_running()?;
        }
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Boolean)?;
            *slot = match r {
                vr::FAILED => self.running.as_ref().is_some_and(|r| r.dynamic.failed),
                vr::OVERWRITE => self.params.overwrite,
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    /// String values; the pointers stay valid until the next call of `get_string`.
    pub fn get_string(&mut self, vrs: &[u32]) -> Res<&[CString]> {
        let mut out = Vec::with_capacity(vrs.len());
        for &r in vrs {
            self.var(r, Type::String)?;
            let s = match r {
                vr::CASE => &self.params.case,
                vr::OUTPUT_DIR => &self.params.output_dir,
                _ => unreachable_vr(r)?,
            };
            out.push(CString::new(s.replace('\0', "")).unwrap_or_default());
        }
        self.strings = out;
        Ok(&self.strings)
    }
}

fn unreachable_vr<T>(r: u32) -> Res<T> {
    Err(Refusal::error(format!(
        "value reference {r} has no value of this type"
    )))
}
