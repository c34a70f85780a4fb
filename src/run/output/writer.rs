//! The writer of `result.nc`: [`ResultWriter`] is fed by the run driver once per series
//! sample. It keeps the series rows and the new break events in a batch, asks the
//! [`FrameScheduler`] which samples become field frames, captures those on the calling
//! thread, and sends everything over a bounded channel to one writer thread that owns the
//! NetCDF file (libnetcdf is not thread safe and deflate runs under its lock). The
//! writer thread defines the file and writes every value from the table of
//! [`format`](super::format), and `sync`s after every frame and every batch, so a run
//! killed at any moment leaves a file that opens with everything synced.
//!
//! The first write error ends the writer thread; the next call on the writer returns it
//! (with the file's path), the run stops, and what was synced stays readable.

use super::format::{
    batch_bytes, copy_records, define, frame_bytes, records_in, write_batch, write_frame,
    write_frame_kind, CaseSource, Header, Records, ResultOptions,
};
use super::frames::{capture_frame, Frame, FrameScheduler, SampleInfo, FRAME_END};
use crate::run::driver::{SeriesRow, Summary};
use crate::solver::records::BreakEvent;
use crate::solver::Solver;
use netcdf::AttributeValue;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;
use std::time::Instant;

/// Series rows sent to the writer in one batch (also sent at every frame and at the end).
pub const SERIES_BATCH: usize = 256;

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
    /// answer once everything before is written and synced (a checkpoint's barrier)
    Sync(Sender<()>),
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

/// What a checkpoint holds of a [`ResultWriter`]: the frame scheduler (with the frames it
/// holds back), the counts of rows seen and of rows, events and frames written, and the
/// last frame written.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct WriterState {
    scheduler: FrameScheduler<Frame>,
    rows_seen: usize,
    rows_sent: usize,
    events_sent: usize,
    frames_sent: usize,
    last_sent: Option<(usize, u32)>,
    capture_seconds: f64,
    blocked_seconds: f64,
}

/// Where [`ResultWriter::resume`] keeps the stopped run's file while it copies from it.
pub fn before_resume(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".before-resume");
    path.with_file_name(name)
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
        let scheduler = FrameScheduler::new(opts.frame_interval, solver.time());
        let state = WriterState {
            scheduler,
            rows_seen: 0,
            rows_sent: 0,
            events_sent: 0,
            frames_sent: 0,
            last_sent: None,
            capture_seconds: 0.0,
            blocked_seconds: 0.0,
        };
        Self::start(path, solver, opts, source, state, None)
    }

    /// Go on writing the `result.nc` of a stopped run from a checkpoint's writer state
    /// ([`ResultWriter::checkpoint`]), with `solver` at the checkpoint's sample. The file
    /// is written anew: the one the run left is moved to `result.nc.before-resume`, its
    /// records up to the checkpoint (synced before the checkpoint was written) are copied
    /// value for value, and it is removed; what the run wrote after the checkpoint is
    /// written again, the same. A resume cut off in the middle of the copy is resumed
    /// from `result.nc.before-resume` again. Fails, naming the file, when it is missing
    /// or holds fewer records than the checkpoint says were synced.
    pub fn resume(
        path: &Path,
        solver: &Solver,
        opts: ResultOptions,
        source: &CaseSource,
        checkpoint: &[u8],
    ) -> Result<ResultWriter, OutputError> {
        let err = |message: String| OutputError {
            path: path.to_path_buf(),
            message,
        };
        let state: WriterState = bincode::deserialize(checkpoint)
            .map_err(|e| err(format!("the checkpoint's writer state does not read: {e}")))?;
        let before = before_resume(path);
        if !before.exists() {
            std::fs::rename(path, &before).map_err(|e| {
                err(format!(
                    "cannot resume the fields: the file of the stopped run cannot be moved \
                     to {}: {e}",
                    before.display()
                ))
            })?;
        }
        let records = Records {
            rows: state.rows_sent,
            events: state.events_sent,
            frames: state.frames_sent,
        };
        Self::start(path, solver, opts, source, state, Some((before, records)))
    }

    /// The writer of a new file, or of one resumed from `from` with its first `records`.
    fn start(
        path: &Path,
        solver: &Solver,
        opts: ResultOptions,
        source: &CaseSource,
        state: WriterState,
        from: Option<(PathBuf, Records)>,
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
            .spawn(move || writer_thread(&thread_path, header, from, rx, ready_tx))
            .map_err(|e| err(format!("cannot start the writer thread: {e}")))?;
        let ready = ready_rx
            .recv()
            .unwrap_or_else(|_| Err("the writer thread stopped".into()));
        if let Err(message) = ready {
            let _ = handle.join();
            return Err(err(message));
        }
        Ok(ResultWriter {
            path: path.to_path_buf(),
            scheduler: state.scheduler,
            opts,
            tx: Some(tx),
            handle: Some(handle),
            rows: Vec::new(),
            rows_sent: state.rows_sent,
            rows_seen: state.rows_seen,
            events_sent: state.events_sent,
            frames_sent: state.frames_sent,
            last_sent: state.last_sent,
            capture_seconds: state.capture_seconds,
            blocked_seconds: state.blocked_seconds,
            failed: None,
        })
    }

    /// The writer's state for a checkpoint at the current sample, after sending the rows
    /// and events not yet sent and waiting until the writer thread has written and synced
    /// everything: the file then holds every record the state counts, and the frames the
    /// scheduler holds back travel in the state.
    pub fn checkpoint(&mut self, solver: &Solver) -> Result<Vec<u8>, OutputError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        self.send_batch(solver)?;
        let (done_tx, done_rx) = channel();
        self.send(Msg::Sync(done_tx))?;
        if done_rx.recv().is_err() {
            let e = self.thread_error();
            self.failed = Some(e.clone());
            return Err(e);
        }
        let state = WriterState {
            scheduler: self.scheduler.clone(),
            rows_seen: self.rows_seen,
            rows_sent: self.rows_sent,
            events_sent: self.events_sent,
            frames_sent: self.frames_sent,
            last_sent: self.last_sent,
            capture_seconds: self.capture_seconds,
            blocked_seconds: self.blocked_seconds,
        };
        bincode::serialize(&state).map_err(|e| OutputError {
            path: self.path.clone(),
            message: format!("cannot serialise the writer state: {e}"),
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

/// Copy the first `n` records of the stopped run's file `before` into `file`, and its
/// `history` with the resume added to it.
fn copy_from(file: &mut netcdf::FileMut, before: &Path, n: Records) -> Result<(), String> {
    let old = netcdf::open(before).map_err(|e| format!("it does not open: {e}"))?;
    let has = records_in(&old).map_err(|e| format!("it does not read: {e}"))?;
    if has.rows < n.rows || has.events < n.events || has.frames < n.frames {
        return Err(format!(
            "it holds {} series rows, {} events and {} whole frames, and the checkpoint \
             needs {}, {} and {}",
            has.rows, has.events, has.frames, n.rows, n.events, n.frames
        ));
    }
    copy_records(&old, file, n).map_err(|e| format!("the copy failed: {e}"))?;
    if let Some(Ok(AttributeValue::Str(h))) = old.attribute("history").map(|a| a.value()) {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let h = format!("{h}; resumed from a checkpoint (unix time {now} s)");
        file.add_attribute("history", h)
            .map_err(|e| format!("cannot write history: {e}"))?;
    }
    Ok(())
}

/// Create the file at `path`, define it from `header`, and for a resumed run copy the
/// stopped run's records into it (then remove the old file).
fn open_result(
    path: &Path,
    header: &Header,
    from: Option<&(PathBuf, Records)>,
) -> Result<netcdf::FileMut, String> {
    let mut file =
        netcdf::create(path).map_err(|e| format!("cannot create the result file: {e}"))?;
    define(&mut file, header)
        .map_err(|e| format!("cannot create the result file: cannot write the mesh: {e}"))?;
    if let Some((before, records)) = from {
        copy_from(&mut file, before, *records)
            .map_err(|m| format!("cannot resume the fields from {}: {m}", before.display()))?;
        file.sync()
            .map_err(|e| format!("cannot write the resumed file: {e}"))?;
        let _ = std::fs::remove_file(before);
    }
    Ok(file)
}

/// What the writer thread does after a message.
enum Next {
    Wait,
    Close,
}

/// Write `path` as a `result.nc` that holds only the static part of `solver`'s model: the
/// mesh, the joints and the attributes, defined exactly as a run's file defines them, with
/// no series sample, frame or break event. This is what `fdem mesh --netcdf` writes, and
/// what a run digest's mesh is regenerated from (`fdem_analysis.core.digest`).
pub fn write_mesh_file(
    path: &Path,
    solver: &Solver,
    opts: &ResultOptions,
    source: &CaseSource,
) -> Result<(), OutputError> {
    let err = |message: String| OutputError {
        path: path.to_path_buf(),
        message,
    };
    if let Err(e) = std::fs::File::create(path) {
        return Err(err(format!("cannot create the mesh file: {e}")));
    }
    let header = Header::of(solver.model(), opts, source);
    let file = open_result(path, &header, None).map_err(err)?;
    file.close()
        .map_err(|e| err(format!("cannot close the mesh file: {e}")))
}

/// Write one message into `file` (and sync it), counting what was written in `stats`.
fn handle(
    file: &mut netcdf::FileMut,
    path: &Path,
    double: bool,
    msg: Msg,
    stats: &mut WriterStats,
) -> Result<Next, String> {
    match msg {
        Msg::Batch {
            first,
            rows,
            first_event,
            events,
        } => {
            let bytes = batch_bytes(rows.len(), events.len());
            check_room(path, bytes, "the series")?;
            write_batch(file, first, &rows, first_event, &events)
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
            write_frame(file, double, index, &frame)
                .and_then(|()| file.sync())
                .map_err(|e| format!("cannot write frame {index} (t = {:e} s): {e}", frame.time))?;
            stats.frames += 1;
        }
        Msg::Kind { index, kind } => {
            write_frame_kind(file, index, kind)
                .and_then(|()| file.sync())
                .map_err(|e| format!("cannot write frame_kind {index}: {e}"))?;
        }
        Msg::Sync(done) => {
            let _ = done.send(());
        }
        Msg::Finish { attrs } => {
            for (k, v) in attrs {
                file.add_attribute(&k, v)
                    .map_err(|e| format!("cannot write attribute {k}: {e}"))?;
            }
            return Ok(Next::Close);
        }
    }
    Ok(Next::Wait)
}

fn writer_thread(
    path: &Path,
    header: Header,
    from: Option<(PathBuf, Records)>,
    rx: Receiver<Msg>,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<WriterStats, String> {
    let t0 = Instant::now();
    let mut file = match open_result(path, &header, from.as_ref()) {
        Ok(f) => f,
        Err(msg) => {
            let _ = ready.send(Err(msg.clone()));
            return Err(msg);
        }
    };
    let _ = ready.send(Ok(()));
    let double = header.opts.double;
    drop(header);
    // a resumed file counts the records copied into it
    let mut stats = WriterStats {
        frames: from.as_ref().map_or(0, |f| f.1.frames),
        series_rows: from.as_ref().map_or(0, |f| f.1.rows),
        events: from.as_ref().map_or(0, |f| f.1.events),
        ..WriterStats::default()
    };
    let mut busy = t0.elapsed();
    let result = (|| -> Result<(), String> {
        while let Ok(msg) = rx.recv() {
            let t = Instant::now();
            let next = handle(&mut file, path, double, msg, &mut stats)?;
            busy += t.elapsed();
            if let Next::Close = next {
                return Ok(());
            }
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
}
