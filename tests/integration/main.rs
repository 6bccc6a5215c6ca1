//! The one integration-test binary (one link step): physics of the SPH core, scene files, the
//! Bevy plugin in headless apps, and the command line. Every test asserts a physical quantity
//! or an exact contract (row counts, line numbers) with a message.

mod buoyancy;
#[cfg(feature = "cli")]
mod cli;
#[cfg(feature = "rapier")]
mod coupling;
mod docs;
#[cfg(feature = "rapier")]
mod exchange;
mod physics;
#[cfg(feature = "rapier")]
mod plugin;
#[cfg(feature = "app")]
mod render;
mod rigid;
mod scenes;
#[cfg(feature = "rapier")]
mod sensors;
mod solvers;
mod surface;
#[cfg(feature = "rapier")]
mod tools;
mod trade;
