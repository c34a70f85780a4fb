//! The validation of a deserialised case: every check names the dotted key it is about
//! ([`Invalid`]), so that the loader can point at the key's line in the file.

use std::fmt;

use super::types::{isclose, Case, Outline, OutputSpec, Shape, FIELD_NAMES};

impl OutputSpec {
    /// The first problem with these options as (dotted key, message), if any.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        let finite_nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !finite_nonneg(self.series_interval) {
            return Some((
                "output.series_interval",
                format!("must be finite and >= 0, got {}", self.series_interval),
            ));
        }
        if !finite_nonneg(self.frame_interval) {
            return Some((
                "output.frame_interval",
                format!("must be finite and >= 0, got {}", self.frame_interval),
            ));
        }
        if let Some(f) = self
            .fields
            .iter()
            .find(|f| !FIELD_NAMES.contains(&f.as_str()))
        {
            return Some((
                "output.fields",
                format!(
                    "unknown field {f:?}; the fields are {}",
                    FIELD_NAMES.join(", ")
                ),
            ));
        }
        if self.precision != "f32" && self.precision != "f64" {
            return Some((
                "output.precision",
                format!("must be \"f32\" or \"f64\", got {:?}", self.precision),
            ));
        }
        if self.deflate_level > 9 {
            return Some((
                "output.deflate_level",
                format!("must be 0 to 9, got {}", self.deflate_level),
            ));
        }
        None
    }
}

/// One semantic problem found by [`Case::validate`]: the dotted key (e.g.
/// `material.poissons_ratio`, `geometry.flaws[0]`, `loading.stop`) and what is wrong.
/// Displays as `"{key} {reason}"`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    /// dotted key path, array entries as `[i]`
    pub key: String,
    /// the rest of the sentence, e.g. "must be positive and finite, got -5"
    pub reason: String,
}

impl Invalid {
    fn new(key: impl Into<String>, reason: impl Into<String>) -> Invalid {
        Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.key, self.reason)
    }
}

impl std::error::Error for Invalid {}

/// A flaw must keep at least this fraction of the specimen's smaller dimension (min(W, H),
/// or 2R for a disc) between every point of it and the outline.
pub const FLAW_MARGIN_FRACTION: f64 = 0.01;

type Check = Result<(), Invalid>;

/// A geometry dimension: its key name in `[geometry]` and its value if given.
type Dim = (&'static str, Option<f64>);

fn positive(key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be positive and finite, got {v}"),
        ))
    }
}

fn non_negative(key: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be finite and >= 0, got {v}"),
        ))
    }
}

fn finite(key: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be finite, got {v}")))
    }
}

/// `v` in the interval from `lo` to `hi`, each end closed or open as told.
fn in_range(key: &str, v: f64, lo: f64, lo_closed: bool, hi: f64, hi_closed: bool) -> Check {
    let above = if lo_closed { v >= lo } else { v > lo };
    let below = if hi_closed { v <= hi } else { v < hi };
    if v.is_finite() && above && below {
        Ok(())
    } else {
        let (l, r) = (
            if lo_closed { '[' } else { '(' },
            if hi_closed { ']' } else { ')' },
        );
        Err(Invalid::new(
            key,
            format!("must be in {l}{lo}, {hi}{r}, got {v}"),
        ))
    }
}

impl Case {
    /// Semantic checks of a deserialised case: finite numbers, signs and ranges, the
    /// dimensions the shape needs, flaws inside the specimen, a usable stop rule, and
    /// fracture energies large enough for the cohesive law at `mesh.element_size`
    /// ([`Case::check_fracture_energies`]). Reports the first problem found.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.validate_material()?;
        self.validate_geometry()?;
        positive("mesh.element_size", self.mesh.element_size)?;
        self.validate_loading()?;
        self.validate_solver()?;
        if let Some((key, message)) = self.output.problem() {
            return Err(Invalid::new(key, message));
        }
        self.fracture_energy_problem(self.mesh.element_size)
    }

    /// Check that the fracture energies leave a positive softening range at element size
    /// `h` (m). The pre-peak work of a joint is `(2/3) f_t o_p` in mode I with
    /// `o_p = 2 h f_t / p` and `(2/3) c s_p` in mode II with `s_p = 2 h c / p`, so
    /// `G_I > (2/3) f_t o_p` and `G_II > (2/3) c s_p` are required. The solver calls this
    /// for every element size it meshes at.
    pub fn check_fracture_energies(&self, h: f64) -> Result<(), String> {
        self.fracture_energy_problem(h).map_err(|e| e.to_string())
    }

    fn fracture_energy_problem(&self, h: f64) -> Check {
        positive("mesh.element_size", h)?;
        let m = &self.material;
        positive("material.joint_penalty", m.joint_penalty)?;
        let modes = [
            (
                "material.fracture_energy_i",
                "mode I",
                "G_I",
                "f_t",
                "o_p",
                m.fracture_energy_i,
                m.tensile_strength,
            ),
            (
                "material.fracture_energy_ii",
                "mode II",
                "G_II",
                "c",
                "s_p",
                m.fracture_energy_ii,
                m.cohesion,
            ),
        ];
        for (key, mode, g_name, f_name, d_name, g, f) in modes {
            positive(key, g)?;
            let d = 2.0 * h * f / m.joint_penalty;
            let needed = 2.0 / 3.0 * f * d;
            if g <= needed {
                return Err(Invalid::new(
                    key,
                    format!(
                        "= {g} J/m2 is too small for the cohesive law at element size \
                         {h} m: {mode} needs {g_name} > (2/3) {f_name} {d_name} = {needed:.4e} \
                         J/m2 with {d_name} = 2 h {f_name} / p = {d:.4e} m, otherwise the \
                         softening range is <= 0; raise {g_name}, raise \
                         material.joint_penalty or use a smaller element size"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_material(&self) -> Check {
        let m = &self.material;
        positive("material.youngs_modulus", m.youngs_modulus)?;
        in_range(
            "material.poissons_ratio",
            m.poissons_ratio,
            0.0,
            true,
            0.5,
            false,
        )?;
        positive("material.density", m.density)?;
        positive("material.tensile_strength", m.tensile_strength)?;
        positive("material.cohesion", m.cohesion)?;
        in_range(
            "material.friction_angle_deg",
            m.friction_angle_deg,
            0.0,
            true,
            90.0,
            false,
        )?;
        positive("material.fracture_energy_i", m.fracture_energy_i)?;
        positive("material.fracture_energy_ii", m.fracture_energy_ii)?;
        positive("material.joint_penalty", m.joint_penalty)?;
        positive("material.contact_penalty", m.contact_penalty)?;
        in_range(
            "material.damping_ratio",
            m.damping_ratio,
            0.0,
            true,
            1.0,
            true,
        )?;
        non_negative("material.mass_damping", m.mass_damping)?;
        non_negative("material.rock_friction", m.rock_friction)
    }

    fn validate_geometry(&self) -> Check {
        let g = &self.geometry;
        let rect = [("width", g.width), ("height", g.height)];
        let disc = [("radius", g.radius)];
        let (shape_name, needed, unused): (&str, &[Dim], &[Dim]) = match g.shape {
            Shape::Rectangle => ("rectangle", &rect, &disc),
            Shape::Disc => ("disc", &disc, &rect),
        };
        for &(name, value) in needed {
            let key = format!("geometry.{name}");
            match value {
                Some(v) => positive(&key, v)?,
                None => {
                    return Err(Invalid::new(
                        key,
                        format!("is required for shape = \"{shape_name}\" but missing"),
                    ))
                }
            }
        }
        for &(name, value) in unused {
            if value.is_some() {
                return Err(Invalid::new(
                    format!("geometry.{name}"),
                    format!("is not used by shape = \"{shape_name}\": remove it"),
                ));
            }
        }
        if let Some(a) = g.flat_angle_deg {
            if g.shape == Shape::Rectangle {
                return Err(Invalid::new(
                    "geometry.flat_angle_deg",
                    "is not used by shape = \"rectangle\": remove it",
                ));
            }
            in_range("geometry.flat_angle_deg", a, 0.0, true, 60.0, true)?;
        }
        self.validate_flaws()
    }

    /// Each flaw's numbers, and every point of it inside the specimen with a margin.
    fn validate_flaws(&self) -> Check {
        let g = &self.geometry;
        let outline = g.outline();
        let margin = FLAW_MARGIN_FRACTION
            * match outline {
                Outline::Rectangle { width, height } => width.min(height),
                Outline::Disc { radius } => 2.0 * radius,
            };
        for (i, flaw) in g.flaws.iter().enumerate() {
            let key = format!("geometry.flaws[{i}]");
            finite(&format!("{key}.centre"), flaw.centre[0])?;
            finite(&format!("{key}.centre"), flaw.centre[1])?;
            positive(&format!("{key}.length"), flaw.length)?;
            finite(&format!("{key}.angle_deg"), flaw.angle_deg)?;
            non_negative(&format!("{key}.aperture"), flaw.aperture)?;
            for p in flaw.outline_points() {
                let inside = match outline {
                    Outline::Rectangle { width, height } => {
                        p[0].abs() <= 0.5 * width - margin && p[1].abs() <= 0.5 * height - margin
                    }
                    Outline::Disc { radius } => {
                        p[0].hypot(p[1]) <= radius - margin
                            && p[1].abs() <= radius * g.flat_half_angle().cos() - margin
                    }
                };
                if !inside {
                    let bound = match outline {
                        Outline::Rectangle { width, height } => format!(
                            "|x| <= {:.6} m and |y| <= {:.6} m",
                            0.5 * width - margin,
                            0.5 * height - margin
                        ),
                        Outline::Disc { radius } => format!(
                            "distance from the centre <= {:.6} m and |y| <= {:.6} m",
                            radius - margin,
                            radius * g.flat_half_angle().cos() - margin
                        ),
                    };
                    return Err(Invalid::new(
                        key,
                        format!(
                            "(centre ({}, {}) m, length {} m, angle {} deg, aperture {} m) \
                             must lie strictly inside the specimen, at least {margin} m from \
                             its outline: point ({:.6}, {:.6}) m breaks {bound}",
                            flaw.centre[0],
                            flaw.centre[1],
                            flaw.length,
                            flaw.angle_deg,
                            flaw.aperture,
                            p[0],
                            p[1]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_loading(&self) -> Check {
        let l = &self.loading;
        non_negative("loading.platen_velocity", l.platen_velocity).map_err(|e| {
            Invalid::new(
                e.key,
                format!(
                    "must be finite and >= 0 (positive closes the platens), got {}",
                    l.platen_velocity
                ),
            )
        })?;
        non_negative("loading.platen_friction", l.platen_friction)?;
        let mut previous: Option<f64> = None;
        for (i, e) in l.schedule.iter().enumerate() {
            let key = format!("loading.schedule[{i}]");
            let time_key = format!("{key}.time");
            positive(&time_key, e.time)?;
            if let Some(p) = previous {
                if e.time <= p || isclose(e.time, p) {
                    return Err(Invalid::new(
                        time_key,
                        format!(
                            "must be later than loading.schedule[{}].time = {p} (times \
                             strictly increasing, not within 1e-9 relative), got {}",
                            i - 1,
                            e.time
                        ),
                    ));
                }
            }
            previous = Some(e.time);
            if e.platen_velocity.is_none() && e.platen_friction.is_none() {
                return Err(Invalid::new(
                    key,
                    "needs at least one of platen_velocity, platen_friction",
                ));
            }
            if let Some(v) = e.platen_velocity {
                let v_key = format!("{key}.platen_velocity");
                non_negative(&v_key, v).map_err(|e| {
                    Invalid::new(
                        e.key,
                        format!("must be finite and >= 0 (positive closes the platens), got {v}"),
                    )
                })?;
            }
            if let Some(mu) = e.platen_friction {
                non_negative(&format!("{key}.platen_friction"), mu)?;
            }
        }
        let s = &l.stop;
        if s.end_time.is_none() && s.end_axial_strain.is_none() && s.post_peak_fraction.is_none() {
            return Err(Invalid::new(
                "loading.stop",
                "needs at least one of end_time, end_axial_strain, post_peak_fraction",
            ));
        }
        if let Some(t) = s.end_time {
            positive("loading.stop.end_time", t)?;
        }
        if let Some(e) = s.end_axial_strain {
            in_range("loading.stop.end_axial_strain", e, 0.0, false, 1.0, false)?;
        }
        if let Some(f) = s.post_peak_fraction {
            in_range("loading.stop.post_peak_fraction", f, 0.0, false, 1.0, false)?;
        }
        Ok(())
    }

    fn validate_solver(&self) -> Check {
        let s = &self.solver;
        in_range("solver.dt_safety", s.dt_safety, 0.0, false, 1.0, true)?;
        non_negative("solver.platen_penalty", s.platen_penalty)?;
        positive(
            "solver.tangential_penalty_ratio",
            s.tangential_penalty_ratio,
        )?;
        in_range(
            "solver.damaged_threshold",
            s.damaged_threshold,
            0.0,
            false,
            1.0,
            false,
        )
    }
}
