//! plato-experiments (in progress).
#![warn(missing_docs)]
