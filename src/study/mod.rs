//! The studies as library functions that return their data (rows with units); writing them
//! out is the caller's.

pub mod convergence;
