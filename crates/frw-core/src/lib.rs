//! # frw-core
//!
//! Ride dynamics of a tracked vehicle with flexible road wheels: the 7-DOF half-vehicle
//! model of the paper (`docs/paper.md`) with the conventions of `docs/model.md`, classical RK4,
//! ISO 8608 road synthesis, spectra with `scipy.signal`'s conventions, modal analysis and
//! linear frequency response, Tables 5–7 metrics, ISO 2631-1 comfort, and the wheel
//! stiffness fit. Pure computation: no files, no printing.
//!
//! ```
//! use frw_core::{scenario::Scenario, simulate::Simulation};
//! let mut sc = Scenario::default();
//! sc.run.duration = 1.0;
//! let run = Simulation::new(&sc, None).unwrap().run_collect().unwrap();
//! assert_eq!(run.len(), 201); // 200 Hz output, t = 0 included
//! ```

#![warn(missing_docs)]

pub mod antialias;
pub mod channels;
pub mod comfort;
pub mod effects;
pub mod ensemble;
pub mod error;
pub mod integrate;
pub mod metrics;
pub mod modal;
pub mod road;
pub mod scenario;
pub mod sensors;
pub mod simulate;
pub mod spectra;
pub mod travel;
pub mod vehicle;
pub mod wheel;

pub use error::{Error, Result};

/// `[f(0), …, f(N − 1)]`, always inlined with `f`: the per-station arrays of the
/// equations. `std::array::from_fn` builds the same, but its closure-calling loop was
/// left out of line once frw's commands moved crate (the generic run loop is compiled in
/// the caller's crate), which made every RK4 stage a call per array: a 100 s run took
/// 0.08 s instead of 0.06 s.
#[inline(always)]
pub(crate) fn each<T: Copy + Default, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut a = [T::default(); N];
    for (i, v) in a.iter_mut().enumerate() {
        *v = f(i);
    }
    a
}

/// The crate version, recorded in logs.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Refuses a CPU that lacks the vector instructions this build was compiled for
/// (`.cargo/config.toml` builds for x86-64-v3: AVX2 and FMA), with a message saying how
/// to build for it, before any of them runs.
pub fn check_cpu() -> std::result::Result<(), String> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        return Err(
            "this build of frw needs a CPU with AVX2 and FMA (x86-64-v3); rebuild it \
                    for this one with RUSTFLAGS=\"-C target-cpu=x86-64\""
                .into(),
        );
    }
    Ok(())
}
