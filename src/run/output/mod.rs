//! `result.nc`: the run's full fields as NetCDF-4 (UGRID-1.0 / CF-1.11), laid out as in
//! `docs/result-format.md`.
//!
//! Inside, from the bottom: `frames` (which samples become field frames and what they
//! hold), `format` (the file's layout declared once: one row per variable, from which it
//! is defined and filled), `writer` ([`ResultWriter`] and its writer thread).

pub mod format;
pub mod frames;
pub mod writer;

pub use format::{CaseSource, ResultOptions, AUTO_FRAMES};
pub use frames::{
    capture_frame, face_cracks, principal_stresses, FaceCracks, FieldSet, Frame, FrameScheduler,
    SampleInfo, FRAME_END, FRAME_FIRST_BREAK, FRAME_FLAG_MEANINGS, FRAME_PEAK, FRAME_POST_PEAK_70,
    FRAME_POST_PEAK_90, FRAME_REGULAR, MAX_HELD_FRAMES,
};
pub use writer::{
    before_resume, refuse_overwrite, room_left, run_files_in, write_mesh_file, OutputError,
    ResultWriter, WriterStats, RUN_FILES, SERIES_BATCH, SPACE_MARGIN,
};
