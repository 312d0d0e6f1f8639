//! The roads a run's wheels feel: one measured or synthetic profile and its averages
//! over the contact-patch lengths asked for, each computed once.

use std::sync::{Arc, Mutex, PoisonError};

use super::Profile;

/// Most patch averages kept: a fit varies the patch length in one Jacobian column and
/// its line search, and comes back to the same few values.
const KEPT: usize = 8;

/// A road and its contact-patch averages ([`Profile::averaged`]), shared by every
/// simulation of one run: the same length gives the same `Arc`, so simulations that
/// feel the same road can share an ensemble without comparing profiles.
#[derive(Debug)]
pub struct FeltRoads {
    road: Arc<Profile>,
    /// (length's bits, average), the most recently asked for last.
    kept: Mutex<Vec<(u64, Arc<Profile>)>>,
}

impl FeltRoads {
    /// No average computed yet.
    pub fn new(road: Arc<Profile>) -> Self {
        FeltRoads {
            road,
            kept: Mutex::new(Vec::new()),
        }
    }

    /// The road itself.
    pub fn road(&self) -> &Arc<Profile> {
        &self.road
    }

    /// The road averaged over a patch of `length` (m), the road itself for none or a
    /// zero length: exactly [`Profile::averaged`]'s.
    pub fn felt(&self, length: Option<f64>) -> Arc<Profile> {
        let Some(length) = length.filter(|&l| l > 0.0) else {
            return Arc::clone(&self.road);
        };
        let key = length.to_bits();
        let lock = || self.kept.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(found) = lock().iter().find(|(k, _)| *k == key) {
            return Arc::clone(&found.1);
        }
        // computed outside the lock: another thread may compute the same average
        // meanwhile, and the first one kept wins
        let averaged = Arc::new(self.road.averaged(length));
        let mut kept = lock();
        if let Some(found) = kept.iter().find(|(k, _)| *k == key) {
            return Arc::clone(&found.1);
        }
        if kept.len() == KEPT {
            kept.remove(0);
        }
        kept.push((key, Arc::clone(&averaged)));
        averaged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_average_is_computed_once_and_is_the_profile_s_own() {
        let z: Vec<f64> = (0..2000).map(|k| (0.37 * k as f64).sin() * 1e-2).collect();
        let road = Arc::new(Profile::from_grid(0.0, 0.05, z));
        let felt = FeltRoads::new(Arc::clone(&road));
        assert!(Arc::ptr_eq(&felt.felt(None), &road));
        assert!(Arc::ptr_eq(&felt.felt(Some(0.0)), &road));
        let a = felt.felt(Some(0.3));
        assert_eq!(*a, road.averaged(0.3));
        assert!(Arc::ptr_eq(&a, &felt.felt(Some(0.3))));
        assert!(!Arc::ptr_eq(&a, &felt.felt(Some(0.31))));
        // the oldest goes once more than KEPT lengths were asked for
        for k in 0..KEPT {
            felt.felt(Some(0.4 + 0.01 * k as f64));
        }
        assert!(!Arc::ptr_eq(&a, &felt.felt(Some(0.3))));
        assert_eq!(*felt.felt(Some(0.3)), *a);
    }
}
