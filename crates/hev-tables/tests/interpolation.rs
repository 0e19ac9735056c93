//! Clamped multilinear interpolation: hand-checked cases in 1, 2 and 3 axes, and properties
//! (multilinear functions are reproduced, results stay within the values, grid points are exact,
//! JSON round trips are bit-exact).

use std::collections::BTreeMap;

use hev_tables::{Axis, EvalError, Provenance, Table, TableSet};
use proptest::prelude::*;

fn table_1d() -> Table {
    Table::new(
        "y",
        "1",
        "1-D test table",
        vec![Axis::new("x", "1", vec![0.0, 1.0, 3.0])],
        vec![10.0, 20.0, 0.0],
    )
    .expect("valid")
}

#[test]
fn one_axis_is_linear_exact_and_clamped() {
    let table = table_1d();
    assert_eq!(table.eval_1d(0.0), 10.0);
    assert_eq!(table.eval_1d(1.0), 20.0);
    assert_eq!(table.eval_1d(3.0), 0.0);
    assert_eq!(table.eval_1d(0.5), 15.0);
    assert_eq!(table.eval_1d(2.0), 10.0);
    assert_eq!(table.eval_1d(-5.0), 10.0);
    assert_eq!(table.eval_1d(7.0), 0.0);
    assert_eq!(table.eval_1d(f64::NEG_INFINITY), 10.0);
    assert_eq!(table.eval_1d(f64::INFINITY), 0.0);
    assert!(table.eval_1d(f64::NAN).is_nan());
}

#[test]
fn two_axes_are_bilinear() {
    // z = 1 + 2 x + 3 y + 4 x y on x in {0, 2}, y in {0, 1, 4}.
    let z = |x: f64, y: f64| 1.0 + 2.0 * x + 3.0 * y + 4.0 * x * y;
    let xs = [0.0, 2.0];
    let ys = [0.0, 1.0, 4.0];
    let values: Vec<f64> = xs
        .iter()
        .flat_map(|&x| ys.iter().map(move |&y| z(x, y)))
        .collect();
    let table = Table::new(
        "z",
        "1",
        "bilinear",
        vec![
            Axis::new("x", "1", xs.to_vec()),
            Axis::new("y", "1", ys.to_vec()),
        ],
        values,
    )
    .expect("valid");
    assert_eq!(table.value_at(&[1, 2]), Some(z(2.0, 4.0)));
    assert_eq!(table.value_at(&[2, 0]), None);
    for (x, y) in [(0.5, 0.5), (1.0, 2.5), (2.0, 3.0), (0.25, 4.0)] {
        assert!((table.eval_2d(x, y) - z(x, y)).abs() < 1e-12, "({x}, {y})");
    }
    // Clamped on each axis separately.
    assert!((table.eval_2d(-1.0, 2.0) - z(0.0, 2.0)).abs() < 1e-12);
    assert!((table.eval_2d(1.0, 10.0) - z(1.0, 4.0)).abs() < 1e-12);
    assert_eq!(table.eval_2d(9.0, -9.0), z(2.0, 0.0));
}

#[test]
fn three_axes_are_trilinear() {
    let corners: Vec<f64> = (0..8).map(|i| f64::from(i * i)).collect();
    let table = Table::new(
        "w",
        "1",
        "trilinear",
        vec![
            Axis::new("a", "1", vec![0.0, 1.0]),
            Axis::new("b", "1", vec![0.0, 1.0]),
            Axis::new("c", "1", vec![0.0, 1.0]),
        ],
        corners.clone(),
    )
    .expect("valid");
    // Last axis fastest: index = 4 a + 2 b + c.
    assert_eq!(table.eval(&[1.0, 0.0, 1.0]), corners[5]);
    assert_eq!(table.eval(&[0.0, 1.0, 0.0]), corners[2]);
    let mean = corners.iter().sum::<f64>() / 8.0;
    assert!((table.eval(&[0.5, 0.5, 0.5]) - mean).abs() < 1e-12);
}

#[test]
fn wrong_dimension_or_nan_gives_nan_or_an_error() {
    let table = table_1d();
    assert!(table.eval(&[]).is_nan());
    assert!(table.eval(&[0.5, 0.5]).is_nan());
    assert!(table.eval_2d(0.5, 0.5).is_nan());
    assert_eq!(table.try_eval(&[0.5]), Ok(15.0));
    assert_eq!(
        table.try_eval(&[0.5, 1.0]),
        Err(EvalError::WrongDimension {
            quantity: "y".into(),
            expected: 1,
            found: 2
        })
    );
    assert_eq!(
        table.try_eval(&[f64::NAN]),
        Err(EvalError::NanCoordinate {
            quantity: "y".into(),
            axis: "x".into()
        })
    );
}

#[test]
fn hand_built_invalid_tables_do_not_panic() {
    let broken = Table {
        quantity: "q".into(),
        unit: "1".into(),
        description: String::new(),
        axes: vec![
            Axis::new("a", "1", vec![]),
            Axis::new("b", "1", vec![3.0, 1.0, f64::NAN]),
        ],
        values: vec![1.0],
    };
    assert!(broken.check().is_err());
    for point in [[0.0, 0.0], [1.0, 2.0], [f64::INFINITY, -1.0]] {
        let _ = broken.eval(&point);
    }
    // Without axes a table is a constant: its one value, and NaN for any coordinate.
    let no_axes = Table {
        axes: vec![],
        ..broken.clone()
    };
    assert_eq!(no_axes.eval(&[]), 1.0);
    assert!(no_axes.eval(&[0.0]).is_nan());
    let no_values = Table {
        values: vec![],
        ..no_axes.clone()
    };
    assert!(no_values.check().is_err());
    assert!(no_values.eval(&[]).is_nan());
}

// --- properties ---------------------------------------------------------------------------------------

/// Strictly increasing breakpoints: a start and positive steps.
fn breakpoints() -> impl Strategy<Value = Vec<f64>> {
    (
        -100.0f64..100.0,
        proptest::collection::vec(0.01f64..50.0, 1..6),
    )
        .prop_map(|(start, steps)| {
            let mut points = vec![start];
            for step in steps {
                let next = points[points.len() - 1] + step;
                points.push(next);
            }
            points
        })
}

/// Grid indices in row-major order (last axis fastest).
fn grid_indices(lengths: &[usize]) -> Vec<Vec<usize>> {
    let mut all = vec![vec![]];
    for &length in lengths {
        all = all
            .into_iter()
            .flat_map(|prefix| {
                (0..length).map(move |i| {
                    let mut next = prefix.clone();
                    next.push(i);
                    next
                })
            })
            .collect();
    }
    all
}

/// f(x) = sum over subsets S of the axes of c_S * prod_{i in S} x_i (bit i of the index of c
/// says whether axis i is in S): linear in each coordinate.
fn multilinear(coefficients: &[f64], x: &[f64]) -> f64 {
    coefficients
        .iter()
        .enumerate()
        .map(|(subset, c)| {
            (0..x.len())
                .filter(|axis| subset & (1 << axis) != 0)
                .fold(*c, |product, axis| product * x[axis])
        })
        .sum()
}

fn table_from(axes_points: &[Vec<f64>], values: Vec<f64>) -> Table {
    let axes = axes_points
        .iter()
        .enumerate()
        .map(|(i, points)| Axis::new(format!("x{i}"), "1", points.clone()))
        .collect();
    Table::new("f", "1", "generated", axes, values).expect("generated table is valid")
}

/// Axes (1 to 3), 2^n coefficients, and a query point that may lie outside the grid.
fn multilinear_case() -> impl Strategy<Value = (Vec<Vec<f64>>, Vec<f64>, Vec<f64>)> {
    proptest::collection::vec(breakpoints(), 1..=3).prop_flat_map(|axes| {
        let n = axes.len();
        let query: Vec<_> = axes
            .iter()
            .map(|points| (points[0] - 20.0)..(points[points.len() - 1] + 20.0))
            .collect();
        (
            Just(axes),
            proptest::collection::vec(-10.0f64..10.0, 1 << n),
            query,
        )
    })
}

proptest! {
    #[test]
    fn multilinear_functions_are_reproduced_with_clamping(
        (axes, coefficients, query) in multilinear_case()
    ) {
        let lengths: Vec<usize> = axes.iter().map(Vec::len).collect();
        let values: Vec<f64> = grid_indices(&lengths)
            .iter()
            .map(|indices| {
                let x: Vec<f64> = indices.iter().zip(&axes).map(|(&i, p)| p[i]).collect();
                multilinear(&coefficients, &x)
            })
            .collect();
        let table = table_from(&axes, values);
        let clamped: Vec<f64> = query
            .iter()
            .zip(&axes)
            .map(|(&x, p)| x.clamp(p[0], p[p.len() - 1]))
            .collect();
        let expected = multilinear(&coefficients, &clamped);
        let largest_coordinate = axes.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
        let scale: f64 = coefficients.iter().map(|c| c.abs()).sum::<f64>()
            * largest_coordinate.powi(axes.len() as i32);
        let actual = table.eval(&query);
        prop_assert!(
            (actual - expected).abs() <= 1e-12 * scale + 1e-12,
            "eval {actual} vs f {expected} at {query:?}"
        );
    }

    #[test]
    fn results_stay_within_the_values(
        axes in proptest::collection::vec(breakpoints(), 1..=3),
        seed_values in proptest::collection::vec(-1e6f64..1e6, 216),
        query in proptest::collection::vec(prop_oneof![
            -200.0f64..200.0,
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
        ], 3),
    ) {
        let count: usize = axes.iter().map(Vec::len).product();
        let values = seed_values[..count].to_vec();
        let table = table_from(&axes, values.clone());
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let result = table.eval(&query[..axes.len()]);
        prop_assert!(result >= min && result <= max, "{result} outside [{min}, {max}]");
    }

    #[test]
    fn grid_points_return_the_stored_value_exactly(
        axes in proptest::collection::vec(breakpoints(), 1..=3),
        seed_values in proptest::collection::vec(any::<f64>().prop_filter("finite", |v| v.is_finite()), 216),
    ) {
        let lengths: Vec<usize> = axes.iter().map(Vec::len).collect();
        let count: usize = lengths.iter().product();
        let table = table_from(&axes, seed_values[..count].to_vec());
        for (flat, indices) in grid_indices(&lengths).iter().enumerate() {
            let x: Vec<f64> = indices.iter().zip(&axes).map(|(&i, p)| p[i]).collect();
            prop_assert_eq!(table.eval(&x).to_bits(), table.values[flat].to_bits());
            prop_assert_eq!(table.value_at(indices), Some(table.values[flat]));
        }
    }

    #[test]
    fn json_round_trip_is_bit_exact(
        raw_points in proptest::collection::vec(
            any::<f64>().prop_filter("finite", |v| v.is_finite()), 2..8),
        values in proptest::collection::vec(
            any::<f64>().prop_filter("finite", |v| v.is_finite()), 8),
        dp_cost in any::<f64>().prop_filter("finite", |v| v.is_finite()),
        name in "[a-z_]{1,16}",
        description in "\\PC{0,40}",
        notes in proptest::option::of("[\\PC\n\t\"\\\\]{0,40}"),
    ) {
        let mut points = raw_points;
        points.sort_by(f64::total_cmp);
        points.dedup_by(|a, b| a == b);
        prop_assume!(points.len() >= 2);
        let table = Table::new(
            "q",
            "N*m",
            description,
            vec![Axis::new("x", "1", points.clone())],
            values[..points.len()].to_vec(),
        )
        .expect("valid");
        let mut set = TableSet::new(Provenance {
            cycle: "udds".into(),
            problem: "em".into(),
            grid: BTreeMap::from([("dt_s".to_owned(), serde_json::json!(dp_cost))]),
            dp_cost,
            dp_cost_unit: "kg".into(),
            tool: "hevdp".into(),
            tool_version: "0.1.0".into(),
            notes,
        });
        set.insert(name.clone(), table);
        let loaded = TableSet::from_json_str(&set.to_json_pretty(), "round-trip").expect("loads");
        prop_assert_eq!(&loaded, &set);
        let bits = |s: &TableSet| -> Vec<u64> {
            let t = &s.tables[&name];
            t.values
                .iter()
                .chain(&t.axes[0].breakpoints)
                .chain(std::iter::once(&s.provenance.dp_cost))
                .map(|v| v.to_bits())
                .collect()
        };
        prop_assert_eq!(bits(&loaded), bits(&set));
    }
}
