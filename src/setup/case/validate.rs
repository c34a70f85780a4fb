//! The validation of a deserialised case: every check names the dotted key it is about
//! ([`Invalid`]), so that the loader can point at the key's line in the file.

use std::fmt;

use super::types::{isclose, Case, Outline, OutputSpec, Shape, FIELD_NAMES};
use crate::setup::plane::{self, P};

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

/// The cohesive law's softening range at element size `h` for one material's or
/// interface's joint values, each key named under `prefix`.
fn fracture_energy_check(m: &crate::setup::case::JointValues, prefix: &str, h: f64) -> Check {
    positive(&format!("{prefix}.joint_penalty"), m.joint_penalty)?;
    let modes = [
        (
            "fracture_energy_i",
            "mode I",
            "G_I",
            "f_t",
            "o_p",
            m.fracture_energy_i,
            m.tensile_strength,
        ),
        (
            "fracture_energy_ii",
            "mode II",
            "G_II",
            "c",
            "s_p",
            m.fracture_energy_ii,
            m.cohesion,
        ),
    ];
    for (name, mode, g_name, f_name, d_name, g, f) in modes {
        let key = format!("{prefix}.{name}");
        positive(&key, g)?;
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
                     {prefix}.joint_penalty or use a smaller element size"
                ),
            ));
        }
    }
    Ok(())
}

/// A material's values, each key named under `prefix` (`material`, `materials.NAME`).
fn check_material(m: &crate::setup::case::Material, prefix: &str) -> Check {
    let k = |name: &str| format!("{prefix}.{name}");
    positive(&k("youngs_modulus"), m.youngs_modulus)?;
    in_range(
        &k("poissons_ratio"),
        m.poissons_ratio,
        0.0,
        true,
        0.5,
        false,
    )?;
    positive(&k("density"), m.density)?;
    positive(&k("tensile_strength"), m.tensile_strength)?;
    positive(&k("cohesion"), m.cohesion)?;
    in_range(
        &k("friction_angle_deg"),
        m.friction_angle_deg,
        0.0,
        true,
        90.0,
        false,
    )?;
    positive(&k("fracture_energy_i"), m.fracture_energy_i)?;
    positive(&k("fracture_energy_ii"), m.fracture_energy_ii)?;
    positive(&k("joint_penalty"), m.joint_penalty)?;
    positive(&k("contact_penalty"), m.contact_penalty)?;
    in_range(&k("damping_ratio"), m.damping_ratio, 0.0, true, 1.0, true)?;
    non_negative(&k("mass_damping"), m.mass_damping)?;
    non_negative(&k("rock_friction"), m.rock_friction)
}

/// The specimen's outline as the geometry checks use it: the margin, and whether a point
/// keeps it.
struct Specimen {
    outline: Outline,
    flat_half_angle: f64,
    /// the polygon outline (counter-clockwise) of `shape = "polygon"`
    polygon: Option<Vec<P>>,
    /// [`FLAW_MARGIN_FRACTION`] of the smaller dimension [m]
    margin: f64,
}

impl Specimen {
    fn of(case: &Case) -> Specimen {
        let g = &case.geometry;
        let outline = g.outline();
        let margin = FLAW_MARGIN_FRACTION
            * match outline {
                Outline::Rectangle { width, height } => width.min(height),
                Outline::Disc { radius } => 2.0 * radius,
                Outline::Polygon { lo, hi } => (hi[0] - lo[0]).min(hi[1] - lo[1]),
            };
        Specimen {
            outline,
            flat_half_angle: g.flat_half_angle(),
            polygon: g.polygon_outline(),
            margin,
        }
    }

    /// Whether `p` keeps the margin inside a rectangle or a disc (convex outlines: a
    /// shape whose points all do lies inside with its sides).
    fn inside_convex(&self, p: P) -> bool {
        let m = self.margin;
        match self.outline {
            Outline::Rectangle { width, height } => {
                p[0].abs() <= 0.5 * width - m && p[1].abs() <= 0.5 * height - m
            }
            Outline::Disc { radius } => {
                p[0].hypot(p[1]) <= radius - m
                    && p[1].abs() <= radius * self.flat_half_angle.cos() - m
            }
            Outline::Polygon { .. } => self.polygon.as_ref().is_some_and(|poly| {
                plane::point_in_polygon(p, poly) && plane::polyline_distance(p, poly, true) >= m
            }),
        }
    }

    /// The first point of the polyline `pts` (`closed` or open) that leaves the specimen's
    /// inside less the margin, or where a side comes within the margin of a polygon
    /// outline: that side's first point.
    fn outside(&self, pts: &[P], closed: bool) -> Option<P> {
        if let Some(&p) = pts.iter().find(|&&p| !self.inside_convex(p)) {
            return Some(p);
        }
        let poly = self.polygon.as_ref()?;
        plane::sides(pts, closed)
            .into_iter()
            .find(|&(a, b)| plane::polylines_distance(&[a, b], false, poly, true) < self.margin)
            .map(|(a, _)| a)
    }

    /// The outline as a polygon (a disc's as 256 sides; flats left out: a conservative
    /// outline for the "outside the specimen" check only).
    fn corners(&self) -> Vec<P> {
        match self.outline {
            Outline::Rectangle { width, height } => {
                let (w, h) = (0.5 * width, 0.5 * height);
                vec![[-w, -h], [w, -h], [w, h], [-w, h]]
            }
            Outline::Disc { radius } => plane::circle_polygon([0.0, 0.0], radius, 256),
            Outline::Polygon { .. } => self.polygon.clone().unwrap_or_default(),
        }
    }

    /// The rule a point breaks, in words.
    fn bound(&self) -> String {
        let m = self.margin;
        match self.outline {
            Outline::Rectangle { width, height } => format!(
                "|x| <= {:.6} m and |y| <= {:.6} m",
                0.5 * width - m,
                0.5 * height - m
            ),
            Outline::Disc { radius } => format!(
                "distance from the centre <= {:.6} m and |y| <= {:.6} m",
                radius - m,
                radius * self.flat_half_angle.cos() - m
            ),
            Outline::Polygon { .. } => {
                format!("inside geometry.outline and at least {m} m from each of its sides")
            }
        }
    }
}

impl Case {
    /// Semantic checks of a deserialised case: finite numbers, signs and ranges, the
    /// dimensions the shape needs, flaws inside the specimen, a usable stop rule, and
    /// fracture energies large enough for the cohesive law at `mesh.element_size`
    /// ([`Case::check_fracture_energies`]). Reports the first problem found.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.validate_material()?;
        match &self.mesh.file {
            None => {
                self.validate_geometry()?;
                if self.mesh.element_size.is_nan() {
                    return Err(Invalid::new(
                        "mesh.element_size",
                        "is missing: give the target element size h [m] (or a Gmsh mesh \
                         as mesh.file)",
                    ));
                }
                positive("mesh.element_size", self.mesh.element_size)?;
                if self.mesh.imported.is_some() {
                    return Err(Invalid::new(
                        "mesh.imported",
                        "is written by fdem when it reads mesh.file: not a key of a case \
                         file",
                    ));
                }
            }
            Some(file) => self.validate_mesh_file(file)?,
        }
        self.validate_loading()?;
        self.validate_solver()?;
        if let Some((key, message)) = self.output.problem() {
            return Err(Invalid::new(key, message));
        }
        if self.mesh.file.is_some() && self.mesh.imported.is_none() {
            // checked at the mesh's element size once it is read (gmsh::complete)
            return Ok(());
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
        let names = self.material_names();
        for (i, name) in names.iter().enumerate() {
            let prefix = if i == 0 {
                "material".to_string()
            } else {
                format!("materials.{name}")
            };
            fracture_energy_check(&self.material_at(i).joint_values(), &prefix, h)?;
        }
        for (i, it) in self.interfaces.iter().enumerate() {
            let (Some(a), Some(b)) = (
                self.material_index(&it.between[0]),
                self.material_index(&it.between[1]),
            ) else {
                continue;
            };
            fracture_energy_check(&self.interface_values(a, b), &format!("interfaces[{i}]"), h)?;
        }
        Ok(())
    }

    fn validate_material(&self) -> Check {
        check_material(&self.material, "material")?;
        for (name, m) in &self.materials {
            let prefix = format!("materials.{name}");
            if name == "default" {
                return Err(Invalid::new(
                    prefix,
                    "is a reserved name (\"default\" is [material]): choose another",
                ));
            }
            check_material(m, &prefix)?;
            let global = [
                (
                    "contact_penalty",
                    m.contact_penalty,
                    self.material.contact_penalty,
                ),
                (
                    "rock_friction",
                    m.rock_friction,
                    self.material.rock_friction,
                ),
                ("mass_damping", m.mass_damping, self.material.mass_damping),
            ];
            for (key, own, base) in global {
                if own != base {
                    return Err(Invalid::new(
                        format!("{prefix}.{key}"),
                        format!(
                            "= {own} differs from material.{key} = {base}: the contact law \
                             and the mass damping are one for the whole specimen (give the \
                             same value)"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The regions' materials named in `[materials]`, their polygons simple and apart, and
    /// each interface between two known, different materials with valid values.
    fn validate_regions(&self, specimen: &Specimen, holes: &[Vec<P>]) -> Check {
        let g = &self.geometry;
        let names = || {
            let mut all: Vec<&str> = self.materials.keys().map(String::as_str).collect();
            all.insert(0, "default");
            all.join(", ")
        };
        if g.regions.len() > 254 {
            return Err(Invalid::new(
                "geometry.regions",
                format!("has {} regions: at most 254", g.regions.len()),
            ));
        }
        for (i, r) in g.regions.iter().enumerate() {
            let key = format!("geometry.regions[{i}]");
            if !self.materials.contains_key(&r.material) {
                return Err(Invalid::new(
                    format!("{key}.material"),
                    format!(
                        "= {:?} names no material: the [materials] are {}",
                        r.material,
                        if self.materials.is_empty() {
                            "none (add a [materials.NAME] table)".to_string()
                        } else {
                            names()
                        }
                    ),
                ));
            }
            if let Some(problem) = plane::polyline_problem(&r.polygon, true) {
                return Err(Invalid::new(
                    format!("{key}.polygon"),
                    format!("is not a simple polygon: {problem}"),
                ));
            }
            let concave = specimen
                .polygon
                .as_ref()
                .is_some_and(|p| !plane::is_convex(p));
            if concave && specimen.outside(&r.polygon, true).is_some() {
                return Err(Invalid::new(
                    key.clone(),
                    "must lie inside a concave outline (only a convex outline, a \
                     rectangle's or a disc's, may cut a region)",
                ));
            }
            if !r.polygon.iter().any(|&p| specimen.inside_convex(p))
                && !specimen
                    .corners()
                    .iter()
                    .any(|&c| plane::point_in_polygon(c, &r.polygon))
                && plane::polylines_distance(&r.polygon, true, &specimen.corners(), true) > 0.0
            {
                return Err(Invalid::new(key, "lies outside the specimen"));
            }
            for (j, other) in g.regions[..i].iter().enumerate() {
                if !plane::polygons_apart(&r.polygon, &other.polygon, 0.0) {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "overlaps or touches geometry.regions[{j}]: regions must be apart \
                             (the rock between them is [material])"
                        ),
                    ));
                }
            }
            for (j, hole) in holes.iter().enumerate() {
                if plane::polylines_distance(&r.polygon, true, hole, true) <= 0.0 {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "crosses or touches geometry.holes[{j}]: a hole must lie inside \
                             one material"
                        ),
                    ));
                }
            }
            for (j, f) in g.flaws.iter().enumerate() {
                let closed = f.aperture > 0.0;
                let line = f.polyline();
                let drawn = if closed {
                    plane::slot_outline(&line, f.aperture)
                } else {
                    line
                };
                if plane::polylines_distance(&r.polygon, true, &drawn, closed) <= 0.0 {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "crosses or touches geometry.flaws[{j}]: a flaw must lie inside \
                             one material"
                        ),
                    ));
                }
            }
        }
        let known = |n: &str| n == "default" || self.materials.contains_key(n);
        let mut seen: Vec<[&str; 2]> = Vec::new();
        for (i, it) in self.interfaces.iter().enumerate() {
            let key = format!("interfaces[{i}]");
            for n in &it.between {
                if !known(n) {
                    return Err(Invalid::new(
                        format!("{key}.between"),
                        format!("names {n:?}, no material: the materials are {}", names()),
                    ));
                }
            }
            if it.between[0] == it.between[1] {
                return Err(Invalid::new(
                    format!("{key}.between"),
                    "names one material twice: an interface is between two",
                ));
            }
            let mut pair = [it.between[0].as_str(), it.between[1].as_str()];
            pair.sort_unstable();
            if let Some(j) = seen.iter().position(|p| *p == pair) {
                return Err(Invalid::new(
                    format!("{key}.between"),
                    format!("repeats interfaces[{j}]: one entry per pair of materials"),
                ));
            }
            seen.push(pair);
            for (name, v) in [
                ("tensile_strength", it.tensile_strength),
                ("cohesion", it.cohesion),
                ("fracture_energy_i", it.fracture_energy_i),
                ("fracture_energy_ii", it.fracture_energy_ii),
            ] {
                if let Some(v) = v {
                    positive(&format!("{key}.{name}"), v)?;
                }
            }
            if let Some(phi) = it.friction_angle_deg {
                in_range(
                    &format!("{key}.friction_angle_deg"),
                    phi,
                    0.0,
                    true,
                    90.0,
                    false,
                )?;
            }
        }
        Ok(())
    }

    /// With `mesh.file`: a `.msh` name, no mesh seed; before the mesh is read
    /// (`mesh.imported` absent) no element size and no geometry key, after it a positive
    /// element size (the geometry is the mesh's, checked as it was read).
    fn validate_mesh_file(&self, file: &str) -> Check {
        if file.trim().is_empty() || !file.to_ascii_lowercase().ends_with(".msh") {
            return Err(Invalid::new(
                "mesh.file",
                format!("= {file:?} is not a Gmsh mesh: give the name of a .msh file (MSH 4.1)"),
            ));
        }
        if self.mesh.seed != 0 {
            return Err(Invalid::new(
                "mesh.seed",
                format!(
                    "= {}: an imported mesh (mesh.file) has one realisation: leave mesh.seed \
                     out (make other meshes in Gmsh, e.g. with another Mesh.RandomSeed)",
                    self.mesh.seed
                ),
            ));
        }
        if self.mesh.imported.is_some() {
            return positive("mesh.element_size", self.mesh.element_size);
        }
        if !self.mesh.element_size.is_nan() {
            return Err(Invalid::new(
                "mesh.element_size",
                "is taken from the mesh with mesh.file (its mean edge): leave it out",
            ));
        }
        let g = &self.geometry;
        let given: [(&str, bool); 9] = [
            ("shape", g.shape != Shape::Mesh),
            ("width", g.width.is_some()),
            ("height", g.height.is_some()),
            ("radius", g.radius.is_some()),
            ("flat_angle_deg", g.flat_angle_deg.is_some()),
            ("outline", g.outline_vertices.is_some()),
            ("holes", !g.holes.is_empty()),
            ("regions", !g.regions.is_empty()),
            ("flaws", !g.flaws.is_empty()),
        ];
        if let Some((key, _)) = given.iter().find(|(_, given)| *given) {
            let how = match *key {
                "flaws" => "give the flaws as physical curves named flaw* in the mesh",
                "regions" => "give the materials as physical surfaces named after them",
                _ => "the mesh is the specimen",
            };
            return Err(Invalid::new(
                format!("geometry.{key}"),
                format!("is not used with mesh.file = {file:?}: {how}; remove it"),
            ));
        }
        Ok(())
    }

    fn validate_geometry(&self) -> Check {
        let g = &self.geometry;
        if g.shape == Shape::Mesh {
            return Err(Invalid::new(
                "geometry.shape",
                "is missing: give \"rectangle\", \"disc\" or \"polygon\" (or a Gmsh mesh as \
                 mesh.file, which is then the geometry)",
            ));
        }
        let rect = [("width", g.width), ("height", g.height)];
        let disc = [("radius", g.radius)];
        let outline = [(
            "outline",
            g.outline_vertices.as_ref().map(|v| v.len() as f64),
        )];
        let none: [Dim; 0] = [];
        let (shape_name, needed, unused): (&str, &[Dim], [&[Dim]; 2]) = match g.shape {
            Shape::Rectangle => ("rectangle", &rect, [&disc, &outline]),
            Shape::Disc => ("disc", &disc, [&rect, &outline]),
            Shape::Polygon => ("polygon", &none, [&rect, &disc]),
            Shape::Mesh => ("mesh", &none, [&rect, &disc]),
        };
        if g.shape == Shape::Polygon && g.outline_vertices.is_none() {
            return Err(Invalid::new(
                "geometry.outline",
                "is required for shape = \"polygon\" but missing: give its vertices as \
                 [[x, y], ...]",
            ));
        }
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
        for &(name, value) in unused.iter().flat_map(|u| u.iter()) {
            if value.is_some() {
                return Err(Invalid::new(
                    format!("geometry.{name}"),
                    format!("is not used by shape = \"{shape_name}\": remove it"),
                ));
            }
        }
        if let Some(a) = g.flat_angle_deg {
            if g.shape != Shape::Disc {
                return Err(Invalid::new(
                    "geometry.flat_angle_deg",
                    format!("is not used by shape = \"{shape_name}\": remove it"),
                ));
            }
            in_range("geometry.flat_angle_deg", a, 0.0, true, 60.0, true)?;
        }
        if let Some(v) = &g.outline_vertices {
            if let Some(problem) = plane::polyline_problem(v, true) {
                return Err(Invalid::new(
                    "geometry.outline",
                    format!("is not a simple polygon: {problem}"),
                ));
            }
        }
        let specimen = Specimen::of(self);
        let holes = self.validate_holes(&specimen)?;
        self.validate_flaws(&specimen, &holes)?;
        self.validate_regions(&specimen, &holes)
    }

    /// Each hole one polygon or one circle, inside the outline with the margin, and apart
    /// from every other hole. Returns the holes as polygons (a circle of 256 sides).
    fn validate_holes(&self, specimen: &Specimen) -> Result<Vec<Vec<P>>, Invalid> {
        let margin = specimen.margin;
        let mut polygons: Vec<Vec<P>> = Vec::new();
        for (i, hole) in self.geometry.holes.iter().enumerate() {
            let key = format!("geometry.holes[{i}]");
            let poly = match (&hole.polygon, &hole.circle) {
                (Some(_), Some(_)) | (None, None) => {
                    return Err(Invalid::new(
                        key,
                        "needs exactly one of polygon = [[x, y], ...] or circle = \
                         { centre = [x, y], radius = r }",
                    ))
                }
                (Some(p), None) => {
                    if let Some(problem) = plane::polyline_problem(p, true) {
                        return Err(Invalid::new(
                            format!("{key}.polygon"),
                            format!("is not a simple polygon: {problem}"),
                        ));
                    }
                    p.clone()
                }
                (None, Some(c)) => {
                    finite(&format!("{key}.circle.centre"), c.centre[0])?;
                    finite(&format!("{key}.circle.centre"), c.centre[1])?;
                    positive(&format!("{key}.circle.radius"), c.radius)?;
                    plane::circle_polygon(c.centre, c.radius, 256)
                }
            };
            if let Some(p) = specimen.outside(&poly, true) {
                return Err(Invalid::new(
                    key,
                    format!(
                        "must lie inside the specimen, at least {margin} m from its outline: \
                         point ({:.6}, {:.6}) m of it does not",
                        p[0], p[1]
                    ),
                ));
            }
            for (j, other) in polygons.iter().enumerate() {
                if !plane::polygons_apart(&poly, other, margin) {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "overlaps geometry.holes[{j}] or comes within {margin} m of it: \
                             holes must be apart"
                        ),
                    ));
                }
            }
            polygons.push(poly);
        }
        Ok(polygons)
    }

    /// Each flaw straight (centre, length, angle) or along a path, and every point of it
    /// inside the specimen and outside the holes with a margin.
    fn validate_flaws(&self, specimen: &Specimen, holes: &[Vec<P>]) -> Check {
        let g = &self.geometry;
        let margin = specimen.margin;
        for (i, flaw) in g.flaws.iter().enumerate() {
            let key = format!("geometry.flaws[{i}]");
            non_negative(&format!("{key}.aperture"), flaw.aperture)?;
            let straight = [
                ("centre", flaw.centre.is_some()),
                ("length", flaw.length.is_some()),
                ("angle_deg", flaw.angle_deg.is_some()),
            ];
            let line = match &flaw.path {
                Some(path) => {
                    if let Some(&(name, _)) = straight.iter().find(|(_, given)| *given) {
                        return Err(Invalid::new(
                            format!("{key}.{name}"),
                            "is not used by a flaw with a path: remove it (a path gives the \
                             flaw's points)",
                        ));
                    }
                    if let Some(problem) = plane::polyline_problem(path, false) {
                        return Err(Invalid::new(
                            format!("{key}.path"),
                            format!("is not a usable open polyline: {problem}"),
                        ));
                    }
                    if flaw.aperture > 0.0 {
                        let slot = plane::slot_outline(path, flaw.aperture);
                        if let Some(problem) = plane::polyline_problem(&slot, true) {
                            return Err(Invalid::new(
                                format!("{key}.aperture"),
                                format!(
                                    "= {} m makes the slot around the path cross itself \
                                     ({problem}): a bend too sharp or sides too short for \
                                     the aperture",
                                    flaw.aperture
                                ),
                            ));
                        }
                    }
                    path.clone()
                }
                None => {
                    if let Some(&(name, _)) = straight.iter().find(|(_, given)| !*given) {
                        return Err(Invalid::new(
                            format!("{key}.{name}"),
                            "is required for a straight flaw but missing (give centre, \
                             length and angle_deg, or a path = [[x, y], ...])",
                        ));
                    }
                    let c = flaw.centre.unwrap_or([0.0; 2]);
                    finite(&format!("{key}.centre"), c[0])?;
                    finite(&format!("{key}.centre"), c[1])?;
                    positive(&format!("{key}.length"), flaw.length.unwrap_or(0.0))?;
                    finite(&format!("{key}.angle_deg"), flaw.angle_deg.unwrap_or(0.0))?;
                    flaw.polyline()
                }
            };
            let shape = flaw.outline_points();
            let bad_point = if flaw.path.is_some() || specimen.polygon.is_some() {
                let closed = flaw.aperture > 0.0;
                let drawn = if closed {
                    plane::slot_outline(&line, flaw.aperture)
                } else {
                    line.clone()
                };
                specimen.outside(&drawn, closed)
            } else {
                shape.iter().copied().find(|&p| !specimen.inside_convex(p))
            };
            if let Some(p) = bad_point {
                let what = match (&flaw.path, flaw.centre, flaw.length, flaw.angle_deg) {
                    (None, Some(c), Some(l), Some(a)) => format!(
                        "(centre ({}, {}) m, length {l} m, angle {a} deg, aperture {} m)",
                        c[0], c[1], flaw.aperture
                    ),
                    _ => format!(
                        "(a path of {} points, aperture {} m)",
                        line.len(),
                        flaw.aperture
                    ),
                };
                return Err(Invalid::new(
                    key,
                    format!(
                        "{what} must lie strictly inside the specimen, at least {margin} m \
                         from its outline: point ({:.6}, {:.6}) m breaks {}",
                        p[0],
                        p[1],
                        specimen.bound()
                    ),
                ));
            }
            for (j, hole) in holes.iter().enumerate() {
                let closed = flaw.aperture > 0.0;
                let drawn = if closed {
                    plane::slot_outline(&line, flaw.aperture)
                } else {
                    line.clone()
                };
                if plane::polylines_distance(&drawn, closed, hole, true) < margin
                    || plane::point_in_polygon(drawn[0], hole)
                {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "meets geometry.holes[{j}] or comes within {margin} m of it: a \
                             flaw must lie in the rock, apart from the holes"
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
        non_negative("loading.confining_pressure", l.confining_pressure)?;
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
            if e.platen_velocity.is_none()
                && e.platen_friction.is_none()
                && e.confining_pressure.is_none()
            {
                return Err(Invalid::new(
                    key,
                    "needs at least one of platen_velocity, platen_friction, \
                     confining_pressure",
                ));
            }
            if let Some(p) = e.confining_pressure {
                non_negative(&format!("{key}.confining_pressure"), p)?;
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
