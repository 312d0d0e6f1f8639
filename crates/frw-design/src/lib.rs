//! # frw-design
//!
//! Choosing the flexible road wheel's stiffness law and the suspension for a mission:
//! the design description ([`problem`]), a generation of designs run in lockstep over the
//! mission's common random roads ([`evaluate`]), Pareto dominance and hypervolume
//! ([`pareto`]), and the search, argmin's particle swarm by decomposition, with the grid
//! of the same budget as its baseline ([`search`]).

pub mod error;
pub mod evaluate;
pub mod pareto;
pub mod problem;
pub mod search;

pub use error::{Error, Result};
