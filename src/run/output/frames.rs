//! The field frames: which samples become frames ([`FrameScheduler`]: a regular
//! interval plus the events first break, peak stress, drops to 90 % and 70 % of the peak,
//! end), which fields they hold ([`FieldSet`]), and their capture from the solver on the
//! solver's thread ([`capture_frame`]), with the joints' crack state reduced to the faces
//! ([`face_cracks`]).

use crate::setup::case::{OutputSpec, FIELD_NAMES};
use crate::solver::state::BROKEN;
use crate::solver::Solver;

/// The frame is on the regular frame interval.
pub const FRAME_REGULAR: u32 = 1;
/// The first sample with a broken joint.
pub const FRAME_FIRST_BREAK: u32 = 2;
/// The largest axial stress seen until it first fell below 90 % of it.
pub const FRAME_PEAK: u32 = 4;
/// The first sample after the peak below 90 % of it.
pub const FRAME_POST_PEAK_90: u32 = 8;
/// The first sample after the peak below 70 % of it.
pub const FRAME_POST_PEAK_70: u32 = 16;
/// The last sample of the run.
pub const FRAME_END: u32 = 32;

/// `flag_meanings` of `frame_kind`, in the order of the bits.
pub const FRAME_FLAG_MEANINGS: &str =
    "regular first_break peak_stress post_peak_90 post_peak_70 end";

/// Frames held back while a peak candidate is unconfirmed, at most.
pub const MAX_HELD_FRAMES: usize = 16;

/// Which fields the frames hold.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FieldSet {
    pub displacement: bool,
    pub velocity: bool,
    pub stress: bool,
    pub principal_stress: bool,
    pub fragment: bool,
    pub damage: bool,
    pub damage_type: bool,
    pub broken: bool,
    pub break_time: bool,
}

impl FieldSet {
    /// The flag of the field of `output.fields` name `name` (`None` for an unknown name):
    /// the one map from the names to the flags.
    fn flag_mut(&mut self, name: &str) -> Option<&mut bool> {
        Some(match name {
            "displacement" => &mut self.displacement,
            "velocity" => &mut self.velocity,
            "stress" => &mut self.stress,
            "principal_stress" => &mut self.principal_stress,
            "fragment" => &mut self.fragment,
            "damage" => &mut self.damage,
            "damage_type" => &mut self.damage_type,
            "broken" => &mut self.broken,
            "break_time" => &mut self.break_time,
            _ => return None,
        })
    }

    /// Whether the set holds the field of `output.fields` name `name`.
    pub fn has(&self, name: &str) -> bool {
        let mut set = *self;
        set.flag_mut(name).is_some_and(|f| *f)
    }

    /// From the case's `output.fields` (names validated by the case).
    pub fn from_spec(spec: &OutputSpec) -> FieldSet {
        let mut set = FieldSet::default();
        for name in FIELD_NAMES {
            if let Some(f) = set.flag_mut(name) {
                *f = spec.has_field(name);
            }
        }
        set
    }
}

/// One sample as the frame scheduler sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleInfo {
    pub time: f64,
    pub axial_stress: f64,
    pub broken: usize,
}

/// Decides which samples become frames, and keeps frame times increasing although the
/// peak is only known after the fact: the running peak's frame and every frame after it
/// are held back until the stress falls below 90 % of the peak at a sample with a broken
/// joint (or a higher peak, the end, or [`MAX_HELD_FRAMES`] frames), then released in time
/// order. A superseded candidate is dropped unless it is also a frame for another reason.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FrameScheduler<T> {
    interval: f64,
    next_regular: f64,
    first_break_done: bool,
    peak: Option<f64>,
    confirmed: bool,
    p90_done: bool,
    p70_done: bool,
    held: Vec<(u32, T)>,
}

impl<T> FrameScheduler<T> {
    /// Regular frames every `interval` seconds from `start` (the first sample is one).
    pub fn new(interval: f64, start: f64) -> FrameScheduler<T> {
        FrameScheduler {
            interval,
            next_regular: start,
            first_break_done: false,
            peak: None,
            confirmed: true,
            p90_done: true,
            p70_done: true,
            held: Vec::new(),
        }
    }

    /// Take one sample; `capture` makes the frame of this sample when it is one. Returns
    /// the frames to write now, in time order, with their `frame_kind` flags.
    pub fn observe(&mut self, s: SampleInfo, capture: impl FnOnce() -> T) -> Vec<(u32, T)> {
        let mut flags = 0;
        let tol = 1e-9 * self.interval;
        if s.time >= self.next_regular - tol {
            flags |= FRAME_REGULAR;
            while self.next_regular <= s.time + tol {
                self.next_regular += self.interval;
            }
        }
        if !self.first_break_done && s.broken > 0 {
            flags |= FRAME_FIRST_BREAK;
            self.first_break_done = true;
        }
        let mut out = Vec::new();
        let new_peak = !s.axial_stress.is_nan() && self.peak.is_none_or(|p| s.axial_stress > p);
        if new_peak {
            if !self.confirmed {
                if let Some(first) = self.held.first_mut() {
                    first.0 &= !FRAME_PEAK;
                }
            }
            out.extend(self.held.drain(..).filter(|(f, _)| *f != 0));
            self.peak = Some(s.axial_stress);
            self.confirmed = false;
            self.p90_done = false;
            self.p70_done = false;
            self.held.push((flags | FRAME_PEAK, capture()));
            return out;
        }
        // a drop counts once a joint has broken (not in an elastic start-up transient)
        if let Some(p) = self.peak.filter(|p| *p > 0.0 && s.broken > 0) {
            if !self.p90_done && s.axial_stress < 0.9 * p {
                flags |= FRAME_POST_PEAK_90;
                self.p90_done = true;
                self.confirmed = true;
            }
            if !self.p70_done && s.axial_stress < 0.7 * p {
                flags |= FRAME_POST_PEAK_70;
                self.p70_done = true;
                self.confirmed = true;
            }
        }
        if flags != 0 {
            self.held.push((flags, capture()));
        }
        if self.confirmed || self.held.len() > MAX_HELD_FRAMES {
            self.confirmed = true;
            out.append(&mut self.held);
        }
        out
    }

    /// The frames still held back (at the end of the run), in time order.
    pub fn drain(&mut self) -> Vec<(u32, T)> {
        self.confirmed = true;
        std::mem::take(&mut self.held)
    }
}

/// The fields of one frame, in f64 (narrowed by the writer when the file is f32).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    pub kind: u32,
    pub series_index: usize,
    pub time: f64,
    pub ux: Vec<f64>,
    pub uy: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub sxx: Vec<f64>,
    pub syy: Vec<f64>,
    pub sxy: Vec<f64>,
    pub s_max: Vec<f64>,
    pub s_min: Vec<f64>,
    pub fragment: Vec<i32>,
    pub damage: Vec<f64>,
    pub damage_type: Vec<f64>,
    pub broken: Vec<i8>,
    pub break_time: Vec<f64>,
    /// per face: the largest `damage` of its joints (with `damage`)
    pub face_damage: Vec<f64>,
    /// per face: the damage type of its most damaged joint, NaN below the damaged
    /// threshold (with `damage_type`)
    pub face_damage_type: Vec<f64>,
    /// per face: its broken joints, 0..3 (with `broken`)
    pub face_broken: Vec<i8>,
}

/// The crack state of the faces, from their joints: what a face-mesh viewer (ParaView's
/// UGRID reader reads the first mesh only) needs to show the fracture pattern.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaceCracks {
    /// the largest damage of the face's joints (0 for a face without joints)
    pub damage: Vec<f64>,
    /// the damage type of the face's most damaged joint (the first of equals, in joint
    /// order) when that damage is at least `threshold`, else NaN
    pub damage_type: Vec<f64>,
    /// the number of the face's joints that are broken
    pub broken: Vec<i8>,
}

/// [`FaceCracks`] of `n_face` faces from the joints' faces (A, B), damage (1 when
/// broken), damage type and broken flags.
pub fn face_cracks(
    n_face: usize,
    joint_faces: &[[u32; 2]],
    damage: &[f64],
    damage_type: &[f64],
    broken: &[bool],
    threshold: f64,
) -> FaceCracks {
    let mut out = FaceCracks {
        damage: vec![0.0; n_face],
        damage_type: vec![f64::NAN; n_face],
        broken: vec![0; n_face],
    };
    // the joint that gave each face its damage (to take its type)
    let mut from: Vec<Option<usize>> = vec![None; n_face];
    for (j, faces) in joint_faces.iter().enumerate() {
        let d = damage.get(j).copied().unwrap_or(0.0);
        for &t in faces {
            let t = t as usize;
            if t >= n_face {
                continue;
            }
            if d > out.damage[t] {
                out.damage[t] = d;
                from[t] = Some(j);
            }
            if broken.get(j).copied().unwrap_or(false) {
                out.broken[t] += 1;
            }
        }
    }
    for (t, j) in from.iter().enumerate() {
        if let Some(j) = *j {
            if out.damage[t] >= threshold {
                out.damage_type[t] = damage_type.get(j).copied().unwrap_or(f64::NAN);
            }
        }
    }
    out
}

/// Principal stresses (max, min) of a plane stress state (xx, yy, xy).
pub fn principal_stresses(s: [f64; 3]) -> (f64, f64) {
    let c = 0.5 * (s[0] + s[1]);
    let r = (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt();
    (c + r, c - r)
}

/// The frame of the solver's current state with the fields of `fields`.
pub fn capture_frame(solver: &Solver, fields: &FieldSet, series_index: usize) -> Frame {
    let model = solver.model();
    let st = solver.state();
    let mut f = Frame {
        series_index,
        time: st.time,
        ..Frame::default()
    };
    if fields.displacement {
        f.ux =
            st.x.iter()
                .zip(&model.x0)
                .map(|(x, x0)| x[0] - x0[0])
                .collect();
        f.uy =
            st.x.iter()
                .zip(&model.x0)
                .map(|(x, x0)| x[1] - x0[1])
                .collect();
    }
    if fields.velocity {
        f.vx = st.v.iter().map(|v| v[0]).collect();
        f.vy = st.v.iter().map(|v| v[1]).collect();
    }
    if fields.stress || fields.principal_stress {
        let s = solver.triangle_stresses();
        if fields.stress {
            f.sxx = s.iter().map(|s| s[0]).collect();
            f.syy = s.iter().map(|s| s[1]).collect();
            f.sxy = s.iter().map(|s| s[2]).collect();
        }
        if fields.principal_stress {
            let p: Vec<(f64, f64)> = s.iter().map(|s| principal_stresses(*s)).collect();
            f.s_max = p.iter().map(|p| p.0).collect();
            f.s_min = p.iter().map(|p| p.1).collect();
        }
    }
    if fields.fragment {
        f.fragment = solver.fragments().0.iter().map(|&i| i as i32).collect();
    }
    let broken = |j: usize| st.joint_status[j] == BROKEN;
    let nj = model.n_joints();
    if fields.damage || fields.damage_type || fields.broken {
        // joint damage (1 when broken), then the faces' crack state from it
        let damage: Vec<f64> = (0..nj)
            .map(|j| {
                if broken(j) {
                    1.0
                } else {
                    let d = st.joint_damage[j];
                    d[0].max(d[1]).max(d[2])
                }
            })
            .collect();
        let faces: Vec<[u32; 2]> = model.joints.iter().map(|j| j.tris).collect();
        let is_broken: Vec<bool> = (0..nj).map(broken).collect();
        let c = face_cracks(
            model.mesh.triangles.len(),
            &faces,
            &damage,
            &st.joint_type,
            &is_broken,
            model.damaged_threshold,
        );
        if fields.damage {
            f.face_damage = c.damage;
            f.damage = damage;
        }
        if fields.damage_type {
            f.face_damage_type = c.damage_type;
        }
        if fields.broken {
            f.face_broken = c.broken;
        }
    }
    if fields.damage_type {
        f.damage_type = st.joint_type.clone();
    }
    if fields.broken {
        f.broken = (0..nj).map(|j| i8::from(broken(j))).collect();
    }
    if fields.break_time {
        f.break_time = (0..nj)
            .map(|j| {
                if broken(j) {
                    st.joint_break_time[j]
                } else {
                    f64::NAN
                }
            })
            .collect();
    }
    f
}

#[cfg(test)]
mod tests;
