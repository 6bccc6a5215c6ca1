//! The one integration-test binary (one link step): physics of the SPH core and the command
//! line. Every test asserts a physical quantity with a tolerance.

mod cli;
mod physics;
