//! plato-policy (in progress).
#![warn(missing_docs)]
