//! `result.nc`: the run's full fields as NetCDF-4 (UGRID-1.0 / CF-1.11), laid out as in
//! `docs/result-format.md`.
//!
//! [`ResultWriter`] is fed by the run driver once per series sample. It keeps the series
//! rows and the new break events in a batch, decides which samples become field frames
//! ([`FrameScheduler`]: a regular interval plus the events first break, peak stress, drops
//! to 90 % and 70 % of the peak, end), captures those frames from the solver on the
//! calling thread, and sends everything over a bounded channel to one writer thread that
//! owns the NetCDF file (libnetcdf is not thread safe and deflate runs under its lock).
//! The writer `sync`s after every frame and every batch, so a run killed at any moment
//! leaves a file that opens with everything synced.
//!
//! The first write error ends the writer thread; the next call on the writer returns it
//! (with the file's path), the run stops, and what was synced stays readable.

use crate::run::driver::{SeriesRow, Summary};
use crate::setup::case::{Case, Outline, OutputSpec};
use crate::setup::model::Model;
use crate::solver::records::BreakEvent;
use crate::solver::state::BROKEN;
use crate::solver::step::{SHEAR_TYPE, TENSILE_TYPE};
use crate::solver::Solver;
use netcdf::{AttributeValue, FileMut};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::Instant;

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

/// Frames when the frame interval is automatic: the estimated stop time / this.
pub const AUTO_FRAMES: f64 = 100.0;

/// Series rows sent to the writer in one batch (also sent at every frame and at the end).
pub const SERIES_BATCH: usize = 256;

/// Frames held back while a peak candidate is unconfirmed, at most.
pub const MAX_HELD_FRAMES: usize = 16;

/// The files a run writes into its output directory (`fdem run`; the FMU writes the
/// first and the last).
pub const RUN_FILES: [&str; 3] = ["result.nc", "series.csv", "summary.json"];

/// Which of [`RUN_FILES`] already exist in `dir` (none when `dir` does not exist).
pub fn run_files_in(dir: &Path) -> Vec<&'static str> {
    RUN_FILES
        .into_iter()
        .filter(|f| dir.join(f).symlink_metadata().is_ok())
        .collect()
}

/// The refusal to write a run into `dir` when it holds a run's files already (`None`
/// when it holds none): the message names the folder, the files and `how` to overwrite.
pub fn refuse_overwrite(dir: &Path, how: &str) -> Option<String> {
    let found = run_files_in(dir);
    if found.is_empty() {
        return None;
    }
    Some(format!(
        "{} already holds the files of a run ({}); they are not overwritten: {how}, or \
         choose another output directory",
        dir.display(),
        found.join(", ")
    ))
}

/// Frames in flight between the solver and the writer thread, at most.
const CHANNEL_FRAMES: usize = 4;

/// An output that cannot be written: the file and what went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct OutputError {
    pub path: PathBuf,
    pub message: String,
}

/// Which fields the frames hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// From the case's `output.fields` (names validated by the case).
    pub fn from_spec(spec: &OutputSpec) -> FieldSet {
        FieldSet {
            displacement: spec.has_field("displacement"),
            velocity: spec.has_field("velocity"),
            stress: spec.has_field("stress"),
            principal_stress: spec.has_field("principal_stress"),
            fragment: spec.has_field("fragment"),
            damage: spec.has_field("damage"),
            damage_type: spec.has_field("damage_type"),
            broken: spec.has_field("broken"),
            break_time: spec.has_field("break_time"),
        }
    }
}

/// How to write `result.nc`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultOptions {
    pub fields: FieldSet,
    /// fields as f64 (else f32)
    pub double: bool,
    /// 0 (off) to 9
    pub deflate_level: u32,
    /// interval of the regular frames [s]; frames are taken at series samples
    pub frame_interval: f64,
    /// interval of the series [s] (recorded as an attribute)
    pub series_interval: f64,
}

impl ResultOptions {
    /// From the case's `[output]` table: `series_interval` is the run's actual interval,
    /// `stop_time` the estimated stop time (for the automatic frame interval).
    pub fn for_case(case: &Case, series_interval: f64, stop_time: Option<f64>) -> ResultOptions {
        let spec = &case.output;
        let frame_interval = if spec.frame_interval > 0.0 {
            spec.frame_interval
        } else {
            stop_time.map_or(series_interval * 20.0, |t| t / AUTO_FRAMES)
        };
        ResultOptions {
            fields: FieldSet::from_spec(spec),
            double: spec.precision == "f64",
            deflate_level: spec.deflate_level,
            // whole series samples, at least one
            frame_interval: frame_interval.max(series_interval),
            series_interval,
        }
    }
}

/// Where a run's case came from, for the file's attributes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaseSource {
    /// the case file's path
    pub path: String,
    /// the case file's own text
    pub text: String,
}

/// What the writer thread did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WriterStats {
    pub frames: usize,
    pub series_rows: usize,
    pub events: usize,
    /// wall time the writer thread spent writing [s]
    pub write_seconds: f64,
    /// wall time the solver's thread spent capturing frames and waiting on the channel [s]
    pub capture_seconds: f64,
    pub blocked_seconds: f64,
    /// size of the file when closed [bytes]
    pub file_bytes: u64,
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
#[derive(Debug, Clone)]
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
#[derive(Debug, Clone, Default, PartialEq)]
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

/// Work for the writer thread.
enum Msg {
    /// series rows from `first` on, and new break events from `first_event` on
    Batch {
        first: usize,
        rows: Vec<SeriesRow>,
        first_event: usize,
        events: Vec<BreakEvent>,
    },
    /// a frame at index `index`
    Frame { index: usize, frame: Box<Frame> },
    /// a new `frame_kind` for frame `index`
    Kind { index: usize, kind: u32 },
    /// global attributes to add, then close
    Finish {
        attrs: Vec<(String, AttributeValue)>,
    },
}

/// Writes one run's `result.nc` from a writer thread (see the module docs).
pub struct ResultWriter {
    path: PathBuf,
    opts: ResultOptions,
    tx: Option<SyncSender<Msg>>,
    handle: Option<JoinHandle<Result<WriterStats, String>>>,
    scheduler: FrameScheduler<Frame>,
    rows: Vec<SeriesRow>,
    rows_sent: usize,
    rows_seen: usize,
    events_sent: usize,
    frames_sent: usize,
    /// series index and kind of the last frame sent
    last_sent: Option<(usize, u32)>,
    capture_seconds: f64,
    blocked_seconds: f64,
    failed: Option<OutputError>,
}

impl std::fmt::Debug for ResultWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResultWriter")
            .field("path", &self.path)
            .field("frames_sent", &self.frames_sent)
            .finish()
    }
}

impl ResultWriter {
    /// Create (overwrite) `path` and write the mesh, the joints and the attributes of
    /// `solver`'s model. Fails, with the path and the reason, when the file cannot be
    /// created; nothing is left running then.
    pub fn create(
        path: &Path,
        solver: &Solver,
        opts: ResultOptions,
        source: &CaseSource,
    ) -> Result<ResultWriter, OutputError> {
        let err = |message: String| OutputError {
            path: path.to_path_buf(),
            message,
        };
        if !(opts.frame_interval.is_finite() && opts.frame_interval > 0.0) {
            return Err(err(format!(
                "the frame interval must be positive, got {:e}",
                opts.frame_interval
            )));
        }
        // the operating system's own reason (no such directory, permission, read-only
        // file system) before libnetcdf, which reports most of them as "Permission denied"
        if let Err(e) = std::fs::File::create(path) {
            return Err(err(format!("cannot create the result file: {e}")));
        }
        let header = Header::of(solver.model(), &opts, source);
        let (tx, rx) = sync_channel::<Msg>(CHANNEL_FRAMES);
        let (ready_tx, ready_rx) = channel::<Result<(), String>>();
        let thread_path = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("fdem-netcdf".into())
            .spawn(move || writer_thread(&thread_path, header, rx, ready_tx))
            .map_err(|e| err(format!("cannot start the writer thread: {e}")))?;
        let ready = ready_rx
            .recv()
            .unwrap_or_else(|_| Err("the writer thread stopped".into()));
        if let Err(message) = ready {
            let _ = handle.join();
            return Err(err(format!("cannot create the result file: {message}")));
        }
        let start = solver.time();
        Ok(ResultWriter {
            path: path.to_path_buf(),
            scheduler: FrameScheduler::new(opts.frame_interval, start),
            opts,
            tx: Some(tx),
            handle: Some(handle),
            rows: Vec::new(),
            rows_sent: 0,
            rows_seen: 0,
            events_sent: 0,
            frames_sent: 0,
            last_sent: None,
            capture_seconds: 0.0,
            blocked_seconds: 0.0,
            failed: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Record one series sample of `solver` (call it for every row of the run, the first
    /// at the start, with the solver at the row's time): the row, the new break events,
    /// and a frame when the scheduler asks for one.
    pub fn sample(&mut self, solver: &Solver, row: &SeriesRow) -> Result<(), OutputError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let index = self.rows_seen;
        self.rows_seen += 1;
        self.rows.push(*row);
        let info = SampleInfo {
            time: row.time,
            axial_stress: row.axial_stress,
            broken: row.broken_total(),
        };
        let t0 = Instant::now();
        let fields = self.opts.fields;
        let frames = self
            .scheduler
            .observe(info, || capture_frame(solver, &fields, index));
        self.capture_seconds += t0.elapsed().as_secs_f64();
        if !frames.is_empty() || self.rows.len() >= SERIES_BATCH {
            self.send_batch(solver)?;
        }
        for (kind, mut frame) in frames {
            frame.kind = kind;
            self.send_frame(frame)?;
        }
        Ok(())
    }

    fn send(&mut self, msg: Msg) -> Result<(), OutputError> {
        let t0 = Instant::now();
        let ok = self.tx.as_ref().is_some_and(|tx| tx.send(msg).is_ok());
        self.blocked_seconds += t0.elapsed().as_secs_f64();
        if ok {
            return Ok(());
        }
        let e = self.thread_error();
        self.failed = Some(e.clone());
        Err(e)
    }

    /// The writer thread's error after it stopped.
    fn thread_error(&mut self) -> OutputError {
        self.tx = None;
        let message = match self.handle.take().map(|h| h.join()) {
            Some(Ok(Err(m))) => m,
            Some(Err(_)) => "the writer thread panicked".into(),
            _ => "the writer thread stopped".into(),
        };
        OutputError {
            path: self.path.clone(),
            message,
        }
    }

    fn send_batch(&mut self, solver: &Solver) -> Result<(), OutputError> {
        let events = solver.break_events();
        let new_events = events.get(self.events_sent..).unwrap_or(&[]).to_vec();
        if self.rows.is_empty() && new_events.is_empty() {
            return Ok(());
        }
        let rows = std::mem::take(&mut self.rows);
        let (first, first_event) = (self.rows_sent, self.events_sent);
        self.rows_sent += rows.len();
        self.events_sent += new_events.len();
        self.send(Msg::Batch {
            first,
            rows,
            first_event,
            events: new_events,
        })
    }

    fn send_frame(&mut self, frame: Frame) -> Result<(), OutputError> {
        let index = self.frames_sent;
        self.frames_sent += 1;
        self.last_sent = Some((frame.series_index, frame.kind));
        self.send(Msg::Frame {
            index,
            frame: Box::new(frame),
        })
    }

    /// End the run, with the solver still at the last sample: the rows and events not yet
    /// sent, the frames held back, the end frame (flagging the last sample's frame when it
    /// has one), `stop_reason` and `summary_json`, then close the file and wait for the
    /// writer thread.
    pub fn finish(
        mut self,
        solver: &Solver,
        summary: Option<&Summary>,
    ) -> Result<WriterStats, OutputError> {
        if let Some(e) = self.failed.take() {
            return Err(e);
        }
        self.send_batch(solver)?;
        let mut frames = self.scheduler.drain();
        let mut retag = None;
        if let Some(last) = self.rows_seen.checked_sub(1) {
            if let Some(f) = frames.last_mut().filter(|f| f.1.series_index == last) {
                f.0 |= FRAME_END;
            } else if !frames.is_empty() || self.last_sent.is_none_or(|(i, _)| i != last) {
                let f = capture_frame(solver, &self.opts.fields, last);
                frames.push((FRAME_END, f));
            } else if let Some((_, kind)) = self.last_sent {
                retag = Some((self.frames_sent - 1, kind | FRAME_END));
            }
        }
        for (kind, mut frame) in frames {
            frame.kind = kind;
            self.send_frame(frame)?;
        }
        if let Some((index, kind)) = retag {
            self.send(Msg::Kind { index, kind })?;
        }
        let mut attrs: Vec<(String, AttributeValue)> = Vec::new();
        if let Some(s) = summary {
            attrs.push(("stop_reason".into(), s.stop_reason.as_str().into()));
            if let Ok(j) = serde_json::to_string_pretty(s) {
                attrs.push(("summary_json".into(), j.into()));
            }
        }
        self.send(Msg::Finish { attrs })?;
        self.tx = None;
        let stats = match self.handle.take().map(|h| h.join()) {
            Some(Ok(Ok(s))) => s,
            Some(Ok(Err(message))) => {
                return Err(OutputError {
                    path: self.path.clone(),
                    message,
                })
            }
            _ => {
                return Err(OutputError {
                    path: self.path.clone(),
                    message: "the writer thread panicked".into(),
                })
            }
        };
        Ok(WriterStats {
            capture_seconds: self.capture_seconds,
            blocked_seconds: self.blocked_seconds,
            ..stats
        })
    }
}

impl Drop for ResultWriter {
    fn drop(&mut self) {
        // closing the channel ends the writer thread, which closes the file
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

// ---------------------------------------------------------------------------------------
// The writer thread
// ---------------------------------------------------------------------------------------

/// Everything the writer thread needs to define the file.
struct Header {
    n_face: usize,
    x0: Vec<[f64; 2]>,
    area: Vec<f64>,
    joints: Vec<[u32; 4]>,
    joint_faces: Vec<[u32; 2]>,
    joint_length: Vec<f64>,
    opts: ResultOptions,
    attrs: Vec<(String, AttributeValue)>,
}

fn min_max(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

/// Every key of a JSON value flattened with dots (`a.b.0.c`), as attributes.
fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, AttributeValue)>) {
    use serde_json::Value;
    match v {
        Value::Null => {}
        Value::Bool(b) => out.push((prefix.into(), if *b { "true" } else { "false" }.into())),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                out.push((prefix.into(), i.into()));
            } else if let Some(x) = n.as_f64() {
                out.push((prefix.into(), x.into()));
            }
        }
        Value::String(s) => out.push((prefix.into(), s.clone().into())),
        Value::Array(a) => {
            if !a.is_empty() && a.iter().all(Value::is_number) {
                let xs: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
                out.push((prefix.into(), xs.into()));
            } else {
                for (i, x) in a.iter().enumerate() {
                    flatten_json(&format!("{prefix}.{i}"), x, out);
                }
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                flatten_json(&format!("{prefix}.{k}"), x, out);
            }
        }
    }
}

impl Header {
    fn of(model: &Model, opts: &ResultOptions, source: &CaseSource) -> Header {
        let case = &model.case;
        let mut a: Vec<(String, AttributeValue)> = Vec::new();
        let mut put = |k: &str, v: AttributeValue| a.push((k.to_string(), v));
        let version = env!("CARGO_PKG_VERSION");
        put("Conventions", "CF-1.11 UGRID-1.0".into());
        let title = if case.title.is_empty() {
            "FDEM run".to_string()
        } else {
            case.title.clone()
        };
        put("title", title.into());
        put(
            "source",
            format!("fdem {version}, 2-D combined finite-discrete element solver").into(),
        );
        put(
            "history",
            format!(
                "written by fdem {version} (unix time {} s)",
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs())
            )
            .into(),
        );
        put("fdem_version", version.into());
        put(
            "case_toml",
            toml::to_string(case).unwrap_or_default().into(),
        );
        let json = serde_json::to_value(case).unwrap_or(serde_json::Value::Null);
        put("case_json", json.to_string().into());
        put("case_source", source.text.clone().into());
        put("case_path", source.path.clone().into());
        let mut flat = Vec::new();
        flatten_json("case", &json, &mut flat);
        a.extend(flat);
        let mut put = |k: &str, v: AttributeValue| a.push((k.to_string(), v));
        match case.geometry.outline() {
            Outline::Rectangle { .. } => put("shape", "rectangle".into()),
            Outline::Disc { radius } => {
                put("shape", "disc".into());
                put("disc_radius_m", radius.into());
            }
        }
        put("specimen_width_m", model.width.into());
        put("specimen_height_m", model.height.into());
        let flaws = &case.geometry.flaws;
        put("flaw_count", (flaws.len() as i32).into());
        put(
            "flaw_angle_deg",
            flaws.first().map_or(f64::NAN, |f| f.angle_deg).into(),
        );
        put("dt_s", model.dt.into());
        put("dt_gershgorin_s", model.dt_gershgorin.into());
        if model.dt_eigenvalue > 0.0 {
            put("dt_eigenvalue_s", model.dt_eigenvalue.into());
        }
        put("element_size_m", model.h.into());
        put("n_triangles", (model.n_triangles() as i64).into());
        put("n_joints", (model.n_joints() as i64).into());
        put("joint_penalty_pa", model.joint_law.penalty.into());
        put("joint_compliance_c", model.joint_compliance.into());
        put(
            "triangle_youngs_modulus_pa",
            model.triangle_youngs_modulus.into(),
        );
        put(
            "triangle_poissons_ratio",
            model.triangle_poissons_ratio.into(),
        );
        put("contact_penalty_pa", model.contact_law.penalty.into());
        let platen = if case.solver.platen_penalty > 0.0 {
            case.solver.platen_penalty
        } else {
            model.contact_law.penalty
        };
        put("platen_penalty_pa", platen.into());
        put(
            "contact_tangential_stiffness_pa_per_m",
            model.contact_law.tangential_stiffness.into(),
        );
        let r = &model.ranges;
        for (name, (lo, hi)) in [
            ("opening_elastic_limit_m", min_max(r.iter().map(|r| r.op))),
            ("opening_softening_range_m", min_max(r.iter().map(|r| r.ot))),
            ("slip_softening_range_m", min_max(r.iter().map(|r| r.st))),
            ("viscosity_pa_s", min_max(model.tri_eta.iter().copied())),
        ] {
            put(&format!("{name}_min"), lo.into());
            put(&format!("{name}_max"), hi.into());
        }
        put("softening_integral", model.softening_integral.into());
        put("mass_damping_per_s", model.mass_damping.into());
        put("damaged_threshold", model.damaged_threshold.into());
        put("damage_type_tensile_min", TENSILE_TYPE.into());
        put("damage_type_shear_max", SHEAR_TYPE.into());
        put("contact_buffer_m", model.contact_buffer.into());
        put("series_interval_s", opts.series_interval.into());
        put("frame_interval_s", opts.frame_interval.into());
        put(
            "field_precision",
            if opts.double { "f64" } else { "f32" }.into(),
        );
        put("deflate_level", (opts.deflate_level as i32).into());
        Header {
            n_face: model.n_triangles(),
            x0: model.x0.clone(),
            area: model.area0.clone(),
            joints: model.joints.iter().map(|j| j.nodes).collect(),
            joint_faces: model.joints.iter().map(|j| j.tris).collect(),
            joint_length: model.ranges.iter().map(|r| r.length).collect(),
            opts: opts.clone(),
            attrs: a,
        }
    }
}

type NcResult<T> = Result<T, netcdf::Error>;

fn put_attrs(v: &mut netcdf::VariableMut<'_>, attrs: &[(&str, AttributeValue)]) -> NcResult<()> {
    for (k, x) in attrs {
        v.put_attribute(k, x.clone())?;
    }
    Ok(())
}

/// What kind of numbers a variable holds.
#[derive(Clone, Copy)]
enum Kind {
    F64,
    Field,
    I32,
    I64,
    I8,
}

struct Defs<'a> {
    file: &'a mut FileMut,
    double: bool,
    deflate: u32,
}

impl Defs<'_> {
    /// Add a variable with its attributes, chunking (for variables along an unlimited
    /// dimension) and deflate.
    fn var(
        &mut self,
        name: &str,
        dims: &[&str],
        kind: Kind,
        chunk: Option<&[usize]>,
        attrs: &[(&str, AttributeValue)],
    ) -> NcResult<()> {
        let mut v = match kind {
            Kind::F64 => self.file.add_variable::<f64>(name, dims)?,
            Kind::Field if !self.double => self.file.add_variable::<f32>(name, dims)?,
            Kind::Field => self.file.add_variable::<f64>(name, dims)?,
            Kind::I32 => self.file.add_variable::<i32>(name, dims)?,
            Kind::I64 => self.file.add_variable::<i64>(name, dims)?,
            Kind::I8 => self.file.add_variable::<i8>(name, dims)?,
        };
        if let Some(c) = chunk {
            v.set_chunking(c)?;
        }
        // 1-D variables along an unlimited dimension (series, events, frame times) are
        // left uncompressed: their last chunk is rewritten by every batch, and a
        // compressed chunk that changes size moves to new file space, so a run killed
        // before the next sync would leave the old index pointing at reused space. An
        // uncompressed chunk keeps its place. Static data is written once, frame fields
        // once per chunk: those are compressed.
        let rewritten = chunk.is_some_and(|c| c.len() == 1);
        if self.deflate > 0 && !dims.is_empty() && !rewritten {
            v.set_compression(self.deflate as i32, true)?;
        }
        put_attrs(&mut v, attrs)
    }
}

fn s(x: &str) -> AttributeValue {
    x.into()
}

/// Units and long name.
fn ul(units: &str, long_name: &str) -> Vec<(&'static str, AttributeValue)> {
    vec![("units", s(units)), ("long_name", s(long_name))]
}

/// Define the file and write the static mesh.
fn define(file: &mut FileMut, h: &Header) -> NcResult<()> {
    let n_node = h.x0.len();
    let n_face = h.n_face;
    let n_joint = h.joints.len();
    for (k, v) in &h.attrs {
        file.add_attribute(k, v.clone())?;
    }
    file.add_dimension("n_node", n_node)?;
    file.add_dimension("n_face", n_face)?;
    file.add_dimension("n_face_nodes", 3)?;
    file.add_dimension("n_joint", n_joint)?;
    file.add_dimension("two", 2)?;
    file.add_unlimited_dimension("series_time")?;
    file.add_unlimited_dimension("time")?;
    file.add_unlimited_dimension("event")?;
    let o = &h.opts;
    let mut d = Defs {
        file,
        double: o.double,
        deflate: o.deflate_level,
    };

    // --- the two topologies
    d.var(
        "mesh",
        &[],
        Kind::I32,
        None,
        &[
            ("cf_role", s("mesh_topology")),
            (
                "long_name",
                s("triangle mesh, reference configuration (split: three nodes per triangle)"),
            ),
            ("topology_dimension", 2i32.into()),
            ("node_coordinates", s("node_x node_y")),
            ("face_node_connectivity", s("face_nodes")),
            ("face_dimension", s("n_face")),
            ("face_coordinates", s("face_x face_y")),
        ],
    )?;
    d.var(
        "joints",
        &[],
        Kind::I32,
        None,
        &[
            ("cf_role", s("mesh_topology")),
            (
                "long_name",
                s("cohesive joints between triangles, as edges over the mesh's nodes"),
            ),
            ("topology_dimension", 1i32.into()),
            ("node_coordinates", s("node_x node_y")),
            ("edge_node_connectivity", s("joint_nodes")),
            ("edge_dimension", s("n_joint")),
            ("edge_coordinates", s("joint_x joint_y")),
        ],
    )?;
    let coord = |axis: &str, what: &str| {
        let mut a = ul("m", &format!("reference {axis} of the {what}"));
        a.push(("standard_name", s(&format!("projection_{axis}_coordinate"))));
        a
    };
    d.var("node_x", &["n_node"], Kind::F64, None, &coord("x", "node"))?;
    d.var("node_y", &["n_node"], Kind::F64, None, &coord("y", "node"))?;
    d.var(
        "face_x",
        &["n_face"],
        Kind::F64,
        None,
        &coord("x", "triangle centroid"),
    )?;
    d.var(
        "face_y",
        &["n_face"],
        Kind::F64,
        None,
        &coord("y", "triangle centroid"),
    )?;
    d.var(
        "face_nodes",
        &["n_face", "n_face_nodes"],
        Kind::I32,
        None,
        &[
            ("cf_role", s("face_node_connectivity")),
            ("long_name", s("nodes of each triangle, anticlockwise")),
            ("start_index", 0i32.into()),
        ],
    )?;
    let mut area = ul("m2", "reference area of the triangle");
    area.extend([("mesh", s("mesh")), ("location", s("face"))]);
    d.var("face_area", &["n_face"], Kind::F64, None, &area)?;
    d.var(
        "joint_x",
        &["n_joint"],
        Kind::F64,
        None,
        &coord("x", "joint midpoint"),
    )?;
    d.var(
        "joint_y",
        &["n_joint"],
        Kind::F64,
        None,
        &coord("y", "joint midpoint"),
    )?;
    d.var(
        "joint_nodes",
        &["n_joint", "two"],
        Kind::I32,
        None,
        &[
            ("cf_role", s("edge_node_connectivity")),
            ("long_name", s("nodes a0 a1 of the joint on triangle A")),
            ("start_index", 0i32.into()),
        ],
    )?;
    d.var(
        "joint_nodes_b",
        &["n_joint", "two"],
        Kind::I32,
        None,
        &[(
            "long_name",
            s("nodes b0 b1 of the joint on triangle B (b0 at a0, b1 at a1)"),
        )],
    )?;
    d.var(
        "joint_faces",
        &["n_joint", "two"],
        Kind::I32,
        None,
        &[("long_name", s("triangles A and B of the joint"))],
    )?;
    let mut jl = ul("m", "reference length of the joint");
    jl.extend([("mesh", s("joints")), ("location", s("edge"))]);
    d.var("joint_length", &["n_joint"], Kind::F64, None, &jl)?;

    // --- series
    let sc: &[usize] = &[1024];
    let series: [(&str, Kind, &str, &str); 24] = [
        (
            "series_time",
            Kind::F64,
            "s",
            "simulated time of the series sample",
        ),
        (
            "platen_displacement",
            Kind::F64,
            "m",
            "top platen travel (approach), positive closes",
        ),
        (
            "platen_velocity",
            Kind::F64,
            "m s-1",
            "platen velocity input, positive closes",
        ),
        (
            "platen_friction",
            Kind::F64,
            "1",
            "platen friction coefficient input",
        ),
        (
            "axial_force",
            Kind::F64,
            "N m-1",
            "axial force per unit thickness, compression positive",
        ),
        (
            "axial_stress",
            Kind::F64,
            "Pa",
            "axial stress (force / specimen width), compression positive",
        ),
        (
            "axial_strain",
            Kind::F64,
            "1",
            "axial strain (platen displacement / specimen height)",
        ),
        (
            "broken_tensile",
            Kind::I32,
            "1",
            "broken joints of tensile damage type",
        ),
        (
            "broken_shear",
            Kind::I32,
            "1",
            "broken joints of shear damage type",
        ),
        (
            "broken_mixed",
            Kind::I32,
            "1",
            "broken joints of mixed damage type",
        ),
        (
            "damaged_joints",
            Kind::I32,
            "1",
            "joints with damage at or above damaged_threshold",
        ),
        (
            "fragments",
            Kind::I32,
            "1",
            "pieces of triangles held together by unbroken joints",
        ),
        (
            "crack_length_tensile",
            Kind::F64,
            "m",
            "reference length of broken tensile joints",
        ),
        (
            "crack_length_shear",
            Kind::F64,
            "m",
            "reference length of broken shear joints",
        ),
        (
            "crack_length_mixed",
            Kind::F64,
            "m",
            "reference length of broken mixed joints",
        ),
        (
            "kinetic_energy",
            Kind::F64,
            "J m-1",
            "kinetic energy per unit thickness",
        ),
        (
            "elastic_energy",
            Kind::F64,
            "J m-1",
            "elastic energy of triangles, joints and contacts",
        ),
        (
            "fracture_energy",
            Kind::F64,
            "J m-1",
            "energy released by joint damage (softening and breakage)",
        ),
        (
            "joint_coupling_energy",
            Kind::F64,
            "J m-1",
            "work of the joints neither stored nor released by damage (Mohr-Coulomb coupling, time integration)",
        ),
        (
            "contact_residual_energy",
            Kind::F64,
            "J m-1",
            "normal work of the contact forces not stored in the contact potential (Munjiza's force is its gradient for rigid motions only; time integration)",
        ),
        (
            "friction_energy",
            Kind::F64,
            "J m-1",
            "energy dissipated by friction",
        ),
        (
            "damping_energy",
            Kind::F64,
            "J m-1",
            "energy dissipated by damping",
        ),
        ("external_work", Kind::F64, "J m-1", "work of the platens"),
        ("series_steps", Kind::I64, "1", "solver steps so far"),
    ];
    for (name, kind, units, long) in series {
        d.var(name, &["series_time"], kind, Some(sc), &ul(units, long))?;
    }

    // --- frames
    d.var(
        "time",
        &["time"],
        Kind::F64,
        Some(&[64]),
        &ul("s", "simulated time of the field frame"),
    )?;
    d.var(
        "frame_kind",
        &["time"],
        Kind::I32,
        Some(&[64]),
        &[
            ("long_name", s("why the frame was written (bit mask)")),
            ("flag_masks", vec![1i32, 2, 4, 8, 16, 32].into()),
            ("flag_meanings", s(FRAME_FLAG_MEANINGS)),
        ],
    )?;
    d.var(
        "frame_series_index",
        &["time"],
        Kind::I32,
        Some(&[64]),
        &[(
            "long_name",
            s("index into series_time of the frame's sample"),
        )],
    )?;
    let f = o.fields;
    let node = |units: &str, long: &str| {
        let mut a = ul(units, long);
        a.extend([("mesh", s("mesh")), ("location", s("node"))]);
        a
    };
    let face = |units: &str, long: &str| {
        let mut a = ul(units, long);
        a.extend([("mesh", s("mesh")), ("location", s("face"))]);
        a
    };
    let edge = |units: &str, long: &str| {
        let mut a = ul(units, long);
        a.extend([("mesh", s("joints")), ("location", s("edge"))]);
        a
    };
    let (tn, tf, tj): (&[&str], &[&str], &[&str]) = (
        &["time", "n_node"],
        &["time", "n_face"],
        &["time", "n_joint"],
    );
    let cn: &[usize] = &[1, n_node.max(1)];
    let cf: &[usize] = &[1, n_face.max(1)];
    let cj: &[usize] = &[1, n_joint.max(1)];
    if f.displacement {
        d.var(
            "node_ux",
            tn,
            Kind::Field,
            Some(cn),
            &node("m", "x displacement of the node"),
        )?;
        d.var(
            "node_uy",
            tn,
            Kind::Field,
            Some(cn),
            &node("m", "y displacement of the node"),
        )?;
    }
    if f.velocity {
        d.var(
            "node_vx",
            tn,
            Kind::Field,
            Some(cn),
            &node("m s-1", "x velocity of the node"),
        )?;
        d.var(
            "node_vy",
            tn,
            Kind::Field,
            Some(cn),
            &node("m s-1", "y velocity of the node"),
        )?;
    }
    if f.stress {
        for (n, l) in [
            (
                "stress_xx",
                "Cauchy stress xx of the triangle, tension positive",
            ),
            (
                "stress_yy",
                "Cauchy stress yy of the triangle, tension positive",
            ),
            ("stress_xy", "Cauchy stress xy of the triangle"),
        ] {
            d.var(n, tf, Kind::Field, Some(cf), &face("Pa", l))?;
        }
    }
    if f.principal_stress {
        d.var(
            "stress_max_principal",
            tf,
            Kind::Field,
            Some(cf),
            &face(
                "Pa",
                "maximum principal stress of the triangle, tension positive",
            ),
        )?;
        d.var(
            "stress_min_principal",
            tf,
            Kind::Field,
            Some(cf),
            &face(
                "Pa",
                "minimum principal stress of the triangle, tension positive",
            ),
        )?;
    }
    if f.fragment {
        let mut a = face("1", "fragment of the triangle");
        a.retain(|(k, _)| *k != "units");
        d.var("fragment_id", tf, Kind::I32, Some(cf), &a)?;
    }
    if f.damage {
        d.var(
            "joint_damage",
            tj,
            Kind::Field,
            Some(cj),
            &edge(
                "1",
                "largest damage of the joint's three points, 1 when broken",
            ),
        )?;
    }
    if f.damage_type {
        d.var(
            "joint_damage_type",
            tj,
            Kind::Field,
            Some(cj),
            &edge(
                "1",
                "damage type of the joint, 0 pure shear to 1 pure tension",
            ),
        )?;
    }
    if f.broken {
        let mut a = edge("1", "joint broken");
        a.retain(|(k, _)| *k != "units");
        a.extend([
            ("flag_values", vec![0i8, 1].into()),
            ("flag_meanings", s("intact broken")),
        ]);
        d.var("joint_broken", tj, Kind::I8, Some(cj), &a)?;
    }
    // the crack state on the face mesh (for viewers that read one mesh)
    if f.damage {
        d.var(
            "face_crack_damage",
            tf,
            Kind::Field,
            Some(cf),
            &face(
                "1",
                "largest joint_damage of the triangle's joints (its cracked edges)",
            ),
        )?;
    }
    if f.damage_type {
        d.var(
            "face_crack_type",
            tf,
            Kind::Field,
            Some(cf),
            &face(
                "1",
                "joint_damage_type of the triangle's most damaged joint, 0 pure shear to \
                 1 pure tension; NaN while that damage is below damaged_threshold",
            ),
        )?;
    }
    if f.broken {
        let mut a = face("1", "number of the triangle's joints that are broken");
        a.retain(|(k, _)| *k != "units");
        a.push(("valid_range", vec![0i8, 3].into()));
        d.var("face_broken_joints", tf, Kind::I8, Some(cf), &a)?;
    }
    if f.break_time {
        d.var(
            "joint_break_time",
            tj,
            Kind::F64,
            Some(cj),
            &edge("s", "time of breakage of the joint, NaN while intact"),
        )?;
    }

    // --- events
    let ec: &[usize] = &[1024];
    d.var(
        "event_time",
        &["event"],
        Kind::F64,
        Some(ec),
        &ul("s", "time of breakage"),
    )?;
    d.var(
        "event_x",
        &["event"],
        Kind::F64,
        Some(ec),
        &ul("m", "x of the joint midpoint at breakage"),
    )?;
    d.var(
        "event_y",
        &["event"],
        Kind::F64,
        Some(ec),
        &ul("m", "y of the joint midpoint at breakage"),
    )?;
    d.var(
        "event_damage_type",
        &["event"],
        Kind::F64,
        Some(ec),
        &ul("1", "damage type, 0 pure shear to 1 pure tension"),
    )?;
    d.var(
        "event_class",
        &["event"],
        Kind::I8,
        Some(ec),
        &[
            ("long_name", s("damage type class of the broken joint")),
            ("flag_values", vec![0i8, 1, 2].into()),
            ("flag_meanings", s("tensile shear mixed")),
        ],
    )?;
    d.var(
        "event_energy",
        &["event"],
        Kind::F64,
        Some(ec),
        &ul("J m-1", "energy the joint dissipated"),
    )?;
    d.var(
        "event_joint",
        &["event"],
        Kind::I32,
        Some(ec),
        &[("long_name", s("index of the broken joint"))],
    )?;

    // --- static data
    let put_f64 = |file: &mut FileMut, name: &str, v: &[f64]| -> NcResult<()> {
        file.variable_mut(name)
            .ok_or_else(|| netcdf::Error::NotFound(name.into()))?
            .put_values(v, ..)
    };
    let put_i32 = |file: &mut FileMut, name: &str, v: &[i32]| -> NcResult<()> {
        file.variable_mut(name)
            .ok_or_else(|| netcdf::Error::NotFound(name.into()))?
            .put_values(v, ..)
    };
    let file = d.file;
    put_i32(file, "mesh", &[0])?;
    put_i32(file, "joints", &[0])?;
    put_f64(
        file,
        "node_x",
        &h.x0.iter().map(|p| p[0]).collect::<Vec<_>>(),
    )?;
    put_f64(
        file,
        "node_y",
        &h.x0.iter().map(|p| p[1]).collect::<Vec<_>>(),
    )?;
    let fx: Vec<f64> = (0..n_face)
        .map(|t| (h.x0[3 * t][0] + h.x0[3 * t + 1][0] + h.x0[3 * t + 2][0]) / 3.0)
        .collect();
    let fy: Vec<f64> = (0..n_face)
        .map(|t| (h.x0[3 * t][1] + h.x0[3 * t + 1][1] + h.x0[3 * t + 2][1]) / 3.0)
        .collect();
    put_f64(file, "face_x", &fx)?;
    put_f64(file, "face_y", &fy)?;
    let fnodes: Vec<i32> = (0..3 * n_face as i32).collect();
    put_i32(file, "face_nodes", &fnodes)?;
    put_f64(file, "face_area", &h.area)?;
    let mid = |k: usize| -> Vec<f64> {
        h.joints
            .iter()
            .map(|j| 0.5 * (h.x0[j[0] as usize][k] + h.x0[j[1] as usize][k]))
            .collect()
    };
    put_f64(file, "joint_x", &mid(0))?;
    put_f64(file, "joint_y", &mid(1))?;
    let ja: Vec<i32> = h
        .joints
        .iter()
        .flat_map(|j| [j[0] as i32, j[1] as i32])
        .collect();
    let jb: Vec<i32> = h
        .joints
        .iter()
        .flat_map(|j| [j[2] as i32, j[3] as i32])
        .collect();
    let jf: Vec<i32> = h
        .joint_faces
        .iter()
        .flat_map(|t| [t[0] as i32, t[1] as i32])
        .collect();
    put_i32(file, "joint_nodes", &ja)?;
    put_i32(file, "joint_nodes_b", &jb)?;
    put_i32(file, "joint_faces", &jf)?;
    put_f64(file, "joint_length", &h.joint_length)?;
    file.sync()
}

fn var<'f>(file: &'f mut FileMut, name: &str) -> NcResult<netcdf::VariableMut<'f>> {
    file.variable_mut(name)
        .ok_or_else(|| netcdf::Error::NotFound(name.into()))
}

type RowF64 = fn(&SeriesRow) -> f64;
type RowCount = fn(&SeriesRow) -> usize;
type EventF64 = fn(&BreakEvent) -> f64;

fn write_batch(
    file: &mut FileMut,
    first: usize,
    rows: &[SeriesRow],
    first_event: usize,
    events: &[BreakEvent],
) -> NcResult<()> {
    let n = rows.len();
    if n > 0 {
        let r = first..first + n;
        let f64s: [(&str, RowF64); 18] = [
            ("series_time", |r| r.time),
            ("platen_displacement", |r| r.platen_displacement),
            ("platen_velocity", |r| r.platen_velocity),
            ("platen_friction", |r| r.platen_friction),
            ("axial_force", |r| r.axial_force),
            ("axial_stress", |r| r.axial_stress),
            ("axial_strain", |r| r.axial_strain),
            ("crack_length_tensile", |r| r.crack_length_tensile),
            ("crack_length_shear", |r| r.crack_length_shear),
            ("crack_length_mixed", |r| r.crack_length_mixed),
            ("kinetic_energy", |r| r.kinetic),
            ("elastic_energy", |r| r.elastic),
            ("fracture_energy", |r| r.fracture),
            ("joint_coupling_energy", |r| r.joint_coupling),
            ("contact_residual_energy", |r| r.contact_residual),
            ("friction_energy", |r| r.friction),
            ("damping_energy", |r| r.damping),
            ("external_work", |r| r.external_work),
        ];
        for (name, get) in f64s {
            let v: Vec<f64> = rows.iter().map(get).collect();
            var(file, name)?.put_values(&v, r.clone())?;
        }
        let i32s: [(&str, RowCount); 5] = [
            ("broken_tensile", |r| r.broken_tensile),
            ("broken_shear", |r| r.broken_shear),
            ("broken_mixed", |r| r.broken_mixed),
            ("damaged_joints", |r| r.damaged_joints),
            ("fragments", |r| r.fragments),
        ];
        for (name, get) in i32s {
            let v: Vec<i32> = rows.iter().map(|x| get(x) as i32).collect();
            var(file, name)?.put_values(&v, r.clone())?;
        }
        let steps: Vec<i64> = rows.iter().map(|x| x.steps as i64).collect();
        var(file, "series_steps")?.put_values(&steps, r)?;
    }
    let m = events.len();
    if m > 0 {
        let r = first_event..first_event + m;
        let ev: [(&str, EventF64); 5] = [
            ("event_time", |e| e.time),
            ("event_x", |e| e.x),
            ("event_y", |e| e.y),
            ("event_damage_type", |e| e.damage_type),
            ("event_energy", |e| e.energy),
        ];
        for (name, get) in ev {
            let v: Vec<f64> = events.iter().map(get).collect();
            var(file, name)?.put_values(&v, r.clone())?;
        }
        let class: Vec<i8> = events
            .iter()
            .map(|e| {
                if e.damage_type >= TENSILE_TYPE {
                    0
                } else if e.damage_type <= SHEAR_TYPE {
                    1
                } else {
                    2
                }
            })
            .collect();
        var(file, "event_class")?.put_values(&class, r.clone())?;
        let joint: Vec<i32> = events.iter().map(|e| e.joint as i32).collect();
        var(file, "event_joint")?.put_values(&joint, r)?;
    }
    Ok(())
}

fn write_frame(file: &mut FileMut, double: bool, index: usize, f: &Frame) -> NcResult<()> {
    let i = index..index + 1;
    var(file, "time")?.put_values(&[f.time], i.clone())?;
    var(file, "frame_kind")?.put_values(&[f.kind as i32], i.clone())?;
    var(file, "frame_series_index")?.put_values(&[f.series_index as i32], i.clone())?;
    let fields: [(&str, &Vec<f64>); 10] = [
        ("node_ux", &f.ux),
        ("node_uy", &f.uy),
        ("node_vx", &f.vx),
        ("node_vy", &f.vy),
        ("stress_xx", &f.sxx),
        ("stress_yy", &f.syy),
        ("stress_xy", &f.sxy),
        ("stress_max_principal", &f.s_max),
        ("stress_min_principal", &f.s_min),
        ("joint_damage", &f.damage),
    ];
    let mut put_field = |name: &str, v: &[f64]| -> NcResult<()> {
        if v.is_empty() {
            return Ok(());
        }
        let mut var = var(file, name)?;
        if double {
            var.put_values(v, (i.clone(), ..))
        } else {
            let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            var.put_values(&v32, (i.clone(), ..))
        }
    };
    for (name, v) in fields {
        put_field(name, v)?;
    }
    put_field("joint_damage_type", &f.damage_type)?;
    put_field("face_crack_damage", &f.face_damage)?;
    put_field("face_crack_type", &f.face_damage_type)?;
    if !f.face_broken.is_empty() {
        var(file, "face_broken_joints")?.put_values(&f.face_broken, (i.clone(), ..))?;
    }
    if !f.fragment.is_empty() {
        var(file, "fragment_id")?.put_values(&f.fragment, (i.clone(), ..))?;
    }
    if !f.broken.is_empty() {
        var(file, "joint_broken")?.put_values(&f.broken, (i.clone(), ..))?;
    }
    if !f.break_time.is_empty() {
        var(file, "joint_break_time")?.put_values(&f.break_time, (i, ..))?;
    }
    Ok(())
}

/// Room left for `path` to grow [bytes]: the smaller of the free space of its file system
/// (for an unprivileged user) and the process's file size limit less the file's size.
/// `None` when neither can be read.
pub fn room_left(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let len = std::fs::metadata(path).map_or(0, |m| m.len());
    let mut room: Option<u64> = None;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) {
        // SAFETY: statvfs writes into a zeroed struct of the right type; c is a valid C
        // string that outlives the call.
        let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
        if unsafe { libc::statvfs(c.as_ptr(), &mut st) } == 0 {
            room = Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64));
        }
    }
    // SAFETY: getrlimit writes into a zeroed struct of the right type.
    let mut lim: libc::rlimit = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrlimit(libc::RLIMIT_FSIZE, &mut lim) } == 0
        && lim.rlim_cur != libc::RLIM_INFINITY
    {
        let left = (lim.rlim_cur as u64).saturating_sub(len);
        room = Some(room.map_or(left, |r| r.min(left)));
    }
    room
}

/// Space kept free below [`room_left`] for the file's metadata and its closing [bytes].
pub const SPACE_MARGIN: u64 = 256 * 1024;

/// Refuse a write of about `bytes` (uncompressed) when it might not fit: HDF5 does not
/// survive a failed write (the file can be left unreadable), so the writer stops cleanly
/// before the disk or the file size limit is reached.
fn check_room(path: &Path, bytes: u64, what: &str) -> Result<(), String> {
    match room_left(path) {
        Some(room) if room < bytes.saturating_add(SPACE_MARGIN) => Err(format!(
            "no space left for {what}: it needs up to {:.2} MB (+ {:.2} MB kept for \
             closing the file) and {:.2} MB are left on the disk or below the file size \
             limit; the file is closed with everything written before",
            bytes as f64 / 1e6,
            SPACE_MARGIN as f64 / 1e6,
            room as f64 / 1e6
        )),
        _ => Ok(()),
    }
}

/// Uncompressed bytes of a frame's data.
fn frame_bytes(f: &Frame, double: bool) -> u64 {
    let w = if double { 8 } else { 4 };
    let floats = f.ux.len()
        + f.uy.len()
        + f.vx.len()
        + f.vy.len()
        + f.sxx.len()
        + f.syy.len()
        + f.sxy.len()
        + f.s_max.len()
        + f.s_min.len()
        + f.damage.len()
        + f.damage_type.len()
        + f.face_damage.len()
        + f.face_damage_type.len();
    (floats * w
        + f.fragment.len() * 4
        + f.broken.len()
        + f.face_broken.len()
        + f.break_time.len() * 8
        + 64) as u64
}

fn writer_thread(
    path: &Path,
    header: Header,
    rx: Receiver<Msg>,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<WriterStats, String> {
    let t0 = Instant::now();
    let mut file = match netcdf::create(path) {
        Ok(f) => f,
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return Err(e.to_string());
        }
    };
    if let Err(e) = define(&mut file, &header) {
        let msg = format!("cannot write the mesh: {e}");
        let _ = ready.send(Err(msg.clone()));
        return Err(msg);
    }
    let _ = ready.send(Ok(()));
    let double = header.opts.double;
    drop(header);
    let mut stats = WriterStats::default();
    let mut busy = t0.elapsed();
    let result = (|| -> Result<(), String> {
        while let Ok(msg) = rx.recv() {
            let t = Instant::now();
            match msg {
                Msg::Batch {
                    first,
                    rows,
                    first_event,
                    events,
                } => {
                    let bytes = (rows.len() * 22 * 8 + events.len() * 48) as u64;
                    check_room(path, bytes, "the series")?;
                    write_batch(&mut file, first, &rows, first_event, &events)
                        .and_then(|()| file.sync())
                        .map_err(|e| format!("cannot write the series: {e}"))?;
                    stats.series_rows += rows.len();
                    stats.events += events.len();
                }
                Msg::Frame { index, frame } => {
                    check_room(
                        path,
                        frame_bytes(&frame, double),
                        &format!("frame {index} (t = {:e} s)", frame.time),
                    )?;
                    write_frame(&mut file, double, index, &frame)
                        .and_then(|()| file.sync())
                        .map_err(|e| {
                            format!("cannot write frame {index} (t = {:e} s): {e}", frame.time)
                        })?;
                    stats.frames += 1;
                }
                Msg::Kind { index, kind } => {
                    var(&mut file, "frame_kind")
                        .and_then(|mut v| v.put_values(&[kind as i32], index..index + 1))
                        .and_then(|()| file.sync())
                        .map_err(|e| format!("cannot write frame_kind {index}: {e}"))?;
                }
                Msg::Finish { attrs } => {
                    for (k, v) in attrs {
                        file.add_attribute(&k, v)
                            .map_err(|e| format!("cannot write attribute {k}: {e}"))?;
                    }
                    busy += t.elapsed();
                    return Ok(());
                }
            }
            busy += t.elapsed();
        }
        Ok(())
    })();
    let t = Instant::now();
    let closed = file
        .close()
        .map_err(|e| format!("cannot close the file: {e}"));
    busy += t.elapsed();
    result?;
    closed?;
    stats.write_seconds = busy.as_secs_f64();
    stats.file_bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_with_a_runs_files_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("fdem-refuse-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // a folder that does not exist, and an empty one, hold no run
        assert!(refuse_overwrite(&dir, "pass --overwrite").is_none());
        std::fs::create_dir_all(&dir).expect("temp dir");
        std::fs::write(dir.join("notes.txt"), "mine").expect("write");
        assert!(refuse_overwrite(&dir, "pass --overwrite").is_none());
        std::fs::write(dir.join("summary.json"), "{}").expect("write");
        std::fs::write(dir.join("result.nc"), "").expect("write");
        assert_eq!(run_files_in(&dir), vec!["result.nc", "summary.json"]);
        let m = refuse_overwrite(&dir, "pass --overwrite").expect("refused");
        assert!(m.contains(&dir.display().to_string()), "{m}");
        assert!(
            m.contains("result.nc, summary.json") && m.contains("pass --overwrite"),
            "{m}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn sample(index: usize, stress: f64, broken: usize) -> SampleInfo {
        SampleInfo {
            time: index as f64,
            axial_stress: stress,
            broken,
        }
    }

    /// Feed a series; returns (sample index, flags) of every frame written, in order.
    fn frames(interval: f64, stresses: &[f64], broken_from: usize) -> Vec<(usize, u32)> {
        let mut s = FrameScheduler::new(interval, 0.0);
        let mut out = Vec::new();
        for (i, &x) in stresses.iter().enumerate() {
            let b = usize::from(i >= broken_from);
            out.extend(s.observe(sample(i, x, b), || i));
        }
        out.extend(s.drain());
        out.into_iter().map(|(f, i)| (i, f)).collect()
    }

    #[test]
    fn regular_frames_on_the_interval() {
        let f = frames(3.0, &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], usize::MAX);
        let regular: Vec<usize> = f
            .iter()
            .filter(|(_, k)| k & FRAME_REGULAR != 0)
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(regular, vec![0, 3, 6]);
        // rising stress: only the last sample is the peak candidate
        let peaks: Vec<usize> = f
            .iter()
            .filter(|(_, k)| k & FRAME_PEAK != 0)
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(peaks, vec![7]);
        assert!(
            f.windows(2).all(|w| w[0].0 < w[1].0),
            "in time order: {f:?}"
        );
    }

    #[test]
    fn peak_and_post_peak_frames_in_order() {
        // peak 10 at sample 4, 9.5 then 8.5 (< 90 %), 6.5 (< 70 %)
        let s = [0.0, 2.0, 5.0, 8.0, 10.0, 9.5, 9.2, 8.5, 7.5, 6.5, 5.0];
        let f = frames(4.0, &s, 5);
        let with = |bit: u32| -> Vec<usize> {
            f.iter()
                .filter(|(_, k)| k & bit != 0)
                .map(|(i, _)| *i)
                .collect()
        };
        assert_eq!(with(FRAME_PEAK), vec![4]);
        assert_eq!(with(FRAME_FIRST_BREAK), vec![5]);
        assert_eq!(with(FRAME_POST_PEAK_90), vec![7]);
        assert_eq!(with(FRAME_POST_PEAK_70), vec![9]);
        assert_eq!(with(FRAME_REGULAR), vec![0, 4, 8]);
        // sample 4 is both regular and the peak: one frame
        assert_eq!(f.iter().filter(|(i, _)| *i == 4).count(), 1);
        assert!(
            f.windows(2).all(|w| w[0].0 < w[1].0),
            "in time order: {f:?}"
        );
    }

    #[test]
    fn superseded_peak_candidates_are_dropped() {
        // a local maximum at 2 (not below 90 % afterwards), then a higher one at 5
        let s = [0.0, 5.0, 6.0, 5.9, 5.8, 7.0, 6.0, 1.0];
        let f = frames(100.0, &s, 1);
        assert_eq!(
            f,
            vec![
                (0, FRAME_REGULAR),
                (1, FRAME_FIRST_BREAK),
                (5, FRAME_PEAK),
                (6, FRAME_POST_PEAK_90),
                (7, FRAME_POST_PEAK_70)
            ]
        );
    }

    #[test]
    fn no_post_peak_frames_without_a_broken_joint() {
        // an elastic start-up transient: a drop, but nothing broke
        let s = [0.0, 5.0, 1.0, 2.0, 3.0];
        let f = frames(100.0, &s, usize::MAX);
        assert_eq!(f, vec![(0, FRAME_REGULAR), (1, FRAME_PEAK)]);
    }

    #[test]
    fn held_frames_are_bounded() {
        // a plateau just below the peak: frames are released after MAX_HELD_FRAMES
        let mut s = FrameScheduler::new(1.0, 0.0);
        let mut released = 0;
        for i in 0..40 {
            let x = if i == 1 { 10.0 } else { 9.99 };
            released += s.observe(sample(i, x, 0), || i).len();
            if i == MAX_HELD_FRAMES + 2 {
                assert!(released >= MAX_HELD_FRAMES, "{released}");
            }
        }
        assert_eq!(released + s.drain().len(), 40);
    }

    #[test]
    fn principal_stresses_of_known_states() {
        assert_eq!(principal_stresses([3.0, 1.0, 0.0]), (3.0, 1.0));
        let (a, b) = principal_stresses([0.0, 0.0, 2.0]);
        assert!((a - 2.0).abs() < 1e-15 && (b + 2.0).abs() < 1e-15);
    }

    #[test]
    fn face_cracks_of_a_hand_made_strip() {
        // four faces in a row, joints 0-1, 1-2, 2-3 and a joint naming an unknown face
        let faces = [[0, 1], [1, 2], [2, 3], [3, 9]];
        let damage = [0.05, 1.0, 0.4, 0.4];
        let kind = [0.2, 0.9, 0.1, 0.7];
        let broken = [false, true, false, false];
        let c = face_cracks(4, &faces, &damage, &kind, &broken, 0.1);
        assert_eq!(c.damage, vec![0.05, 1.0, 1.0, 0.4]);
        // face 0: damage 0.05 is below the threshold, so no type
        assert!(c.damage_type[0].is_nan());
        assert_eq!(&c.damage_type[1..3], &[0.9, 0.9]);
        // face 3: joints 2 and 3 tie at 0.4, the first in joint order gives the type
        assert_eq!(c.damage_type[3], 0.1);
        assert_eq!(c.broken, vec![0, 1, 1, 0]);
        // a face with no joint at all
        let lone = face_cracks(1, &[], &[], &[], &[], 0.1);
        assert_eq!(lone.damage, vec![0.0]);
        assert!(lone.damage_type[0].is_nan());
        assert_eq!(lone.broken, vec![0]);
    }
}
