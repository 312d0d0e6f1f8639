//! Pareto dominance among designs (every objective minimised): the non-dominated set, the
//! hypervolume it encloses, and how much of one front another covers.

/// Whether `a` dominates `b`: no worse in every objective and better in one.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// Indices of the points no other point dominates (duplicates keep the first), in the
/// order given.
pub fn front(points: &[Vec<f64>]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            !points
                .iter()
                .enumerate()
                .any(|(j, q)| dominates(q, &points[i]) || (j < i && q == &points[i]))
        })
        .collect()
}

/// The hypervolume (2 or 3 objectives) that `points` dominate up to `reference`, which
/// every point should be below; points beyond it add nothing.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let inside: Vec<&Vec<f64>> = points
        .iter()
        .filter(|p| p.iter().zip(reference).all(|(x, r)| x < r))
        .collect();
    match reference.len() {
        2 => area(
            inside.iter().map(|p| [p[0], p[1]]).collect(),
            [reference[0], reference[1]],
        ),
        3 => {
            // slices along the third objective: between consecutive values the dominated
            // region's cross-section is the 2-D area of the points at or below them
            let mut zs: Vec<f64> = inside.iter().map(|p| p[2]).collect();
            zs.sort_by(f64::total_cmp);
            zs.dedup();
            zs.push(reference[2]);
            zs.windows(2)
                .map(|w| {
                    let slice = inside
                        .iter()
                        .filter(|p| p[2] <= w[0])
                        .map(|p| [p[0], p[1]])
                        .collect();
                    area(slice, [reference[0], reference[1]]) * (w[1] - w[0])
                })
                .sum()
        }
        n => panic!("hypervolume of {n} objectives: only 2 or 3"),
    }
}

/// The area two objectives' points dominate up to `r`.
fn area(mut pts: Vec<[f64; 2]>, r: [f64; 2]) -> f64 {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    // a staircase: sweep in x; between two points' x the lowest y so far sets the height
    let (mut total, mut best_y) = (0.0, r[1]);
    let mut last_x = None::<f64>;
    for p in &pts {
        if let Some(x0) = last_x {
            total += (p[0] - x0) * (r[1] - best_y);
        }
        best_y = best_y.min(p[1]);
        last_x = Some(p[0]);
    }
    if let Some(x0) = last_x {
        total += (r[0] - x0) * (r[1] - best_y);
    }
    total
}

/// The share of `b`'s points that some point of `a` dominates or equals (Zitzler's
/// coverage C(a, b)).
pub fn coverage(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let covered = b
        .iter()
        .filter(|q| a.iter().any(|p| p == *q || dominates(p, q)))
        .count();
    covered as f64 / b.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_only_the_non_dominated() {
        let p = vec![
            vec![1.0, 5.0],
            vec![2.0, 3.0],
            vec![3.0, 4.0], // dominated by [2, 3]
            vec![4.0, 1.0],
            vec![2.0, 3.0], // a duplicate
        ];
        assert_eq!(front(&p), vec![0, 1, 3]);
    }

    #[test]
    fn hypervolume_of_known_staircases() {
        // one point: the box to the reference
        assert!((hypervolume(&[vec![1.0, 1.0]], &[3.0, 2.0]) - 2.0).abs() < 1e-12);
        // two points: the union of [1,3]×[2,3] and [2,3]×[1,3]
        let hv = hypervolume(&[vec![1.0, 2.0], vec![2.0, 1.0]], &[3.0, 3.0]);
        assert!((hv - 3.0).abs() < 1e-12, "{hv}");
        // a dominated point adds nothing
        let with = hypervolume(
            &[vec![1.0, 2.0], vec![2.0, 1.0], vec![2.5, 2.5]],
            &[3.0, 3.0],
        );
        assert!((with - hv).abs() < 1e-12);
        // three objectives: a unit cube's corner point, and two overlapping boxes
        assert!((hypervolume(&[vec![0.0, 0.0, 0.0]], &[1.0, 1.0, 1.0]) - 1.0).abs() < 1e-12);
        let two = hypervolume(
            &[vec![0.0, 0.5, 0.0], vec![0.5, 0.0, 0.5]],
            &[1.0, 1.0, 1.0],
        );
        // 0.5 (first box) + 0.5·1·0.5 (second) − overlap 0.5·0.5·0.5
        assert!((two - 0.625).abs() < 1e-12, "{two}");
    }

    #[test]
    fn coverage_counts_dominated_and_equal_points() {
        let a = vec![vec![1.0, 1.0]];
        let b = vec![vec![1.0, 1.0], vec![2.0, 2.0], vec![0.5, 3.0]];
        assert!((coverage(&a, &b) - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(coverage(&b, &a), 1.0);
    }
}
