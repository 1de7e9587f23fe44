//! plato-algos (in progress).
#![warn(missing_docs)]
