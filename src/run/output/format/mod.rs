//! The layout of `result.nc`, declared once: [`DIMENSIONS`] and [`VARIABLES`], one row per
//! variable (name, dimensions, type, units, long name, attributes, which `output.fields`
//! entry selects it, and where its values come from). The writer defines the file from
//! these rows and fills every variable through its row's [`Source`], so a new field is one
//! row (and its line in `docs/result-format.md`, which a test holds against this table).
//! The global attributes are made by [`Header::of`] from the model and the case.
//!
//! Inside, from the bottom: `header` (the options and the global attributes), `table`
//! (the rows, declarations only), `write` (the file defined, filled, counted and copied
//! from the rows).

mod header;
mod table;
#[cfg(test)]
mod tests;
mod write;

pub use header::{CaseSource, Header, ResultOptions, AUTO_FRAMES};
pub use table::{
    At, Attr, FieldValues, Kind, Len, Num, Source, Values, Var, DIMENSIONS, VARIABLES,
};
pub use write::{
    batch_bytes, copy_records, define, frame_bytes, records_in, write_batch, write_frame,
    write_frame_kind, NcResult, Records, COMPLETE_MARK,
};
