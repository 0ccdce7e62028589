//! The contents of the result files of `envelope` and `check`, built from the library's
//! results: the rows of `envelope.csv`, the `envelope.json` record, the text of `envelope.md`
//! and of `check.md`, and the design table printed on the terminal. Writing the bytes is the
//! binary's. (The `simulate` records, with the unit conversions every module uses, are in
//! [`crate::output`].)

pub mod check;
pub mod envelope;
