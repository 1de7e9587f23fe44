//! plato-world (in progress).
#![warn(missing_docs)]
