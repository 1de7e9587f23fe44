//! plato-ilqg (in progress).
#![warn(missing_docs)]
