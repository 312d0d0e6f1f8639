//! Sweeps stream their rows in grid order, and the points that share a road run in one
//! ensemble with exactly the numbers each gives alone.

use std::path::Path;

use frw_io::scenario_file::ScenarioFile;
use frw_ops::run::{run_batch, run_figures};
use frw_ops::sweep::Grid;

fn base() -> ScenarioFile {
    ScenarioFile::parse(
        "[run]\nduration = 2.0\n[road]\nclass = \"E\"\n",
        Path::new("<test>"),
    )
    .unwrap()
}

fn values(v: &[f64]) -> Vec<toml::Value> {
    v.iter().map(|&x| toml::Value::Float(x)).collect()
}

#[test]
fn points_on_one_road_run_together_and_give_what_each_gives_alone() {
    let grid = Grid::new(
        Path::new("<sweep>"),
        base(),
        vec![
            ("speed".into(), values(&[8.0, 12.0])),
            ("hull_mass".into(), values(&[4500.0, 5000.0, 5500.0])),
            ("suspension_damping".into(), values(&[15e3, 25e3])),
            (
                "law".into(),
                vec![
                    toml::Value::String("linear".into()),
                    toml::Value::String("quadratic".into()),
                ],
            ),
        ],
    )
    .unwrap();
    let points: Vec<ScenarioFile> = (0..grid.len()).map(|i| grid.point(i).unwrap()).collect();
    // every chunk of the stream, and the whole grid at once; every point shares its
    // road with another in each, so all run in ensembles, none alone
    for chunk in [&points[..4], &points[4..9], &points[..]] {
        let batch = run_batch(chunk);
        assert_eq!(batch.in_ensembles, chunk.len());
        for (sf, together) in chunk.iter().zip(batch.figures) {
            assert_eq!(together.unwrap(), run_figures(sf).unwrap());
        }
    }
}

#[test]
fn the_stream_hands_on_every_row_in_grid_order() {
    let grid = Grid::new(
        Path::new("<sweep>"),
        base(),
        vec![
            (
                "seed".into(),
                vec![
                    toml::Value::Integer(1),
                    toml::Value::Integer(2),
                    toml::Value::Integer(3),
                ],
            ),
            ("hull_mass".into(), values(&[4500.0, 5000.0, 5500.0])),
        ],
    )
    .unwrap();
    let mut rows = vec![];
    let count = std::sync::atomic::AtomicUsize::new(0);
    grid.stream(
        3,
        &|| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
        &mut |r| {
            rows.push(r);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(count.into_inner(), grid.len());
    assert_eq!(
        rows.iter().map(|r| r.index).collect::<Vec<_>>(),
        (0..grid.len()).collect::<Vec<_>>()
    );
    for r in &rows {
        let alone = grid.run_points(&[r.index]).remove(0).unwrap();
        assert_eq!(r, &alone);
    }
    // a row the consumer refuses stops the stream with its error
    let mut seen = 0;
    let e = grid
        .stream(2, &|| {}, &mut |_| {
            seen += 1;
            if seen == 2 {
                Err(frw_ops::Error::Input("full".into()))
            } else {
                Ok(())
            }
        })
        .unwrap_err();
    assert!(e.to_string().contains("full"));
}
