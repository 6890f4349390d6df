//! The distance templates of paper.md eq. 3, value by value.

use cnn_core::{Moore, VonNeumann};
use cnn_templates::{CellSize, DistanceTemplate, Metric, TemplateError};

const S2: f64 = std::f64::consts::SQRT_2;

#[test]
fn moore_1_unit_cells() {
    let euclid = DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap();
    assert_eq!(
        euclid.distances(),
        &[S2, 1.0, S2, 1.0, 0.0, 1.0, S2, 1.0, S2]
    );
    let octile = DistanceTemplate::new(Moore(1), Metric::Octile, CellSize::UNIT).unwrap();
    assert_eq!(octile.distances(), euclid.distances());
    let manhattan = DistanceTemplate::new(Moore(1), Metric::Manhattan, CellSize::UNIT).unwrap();
    assert_eq!(
        manhattan.distances(),
        &[2.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 2.0]
    );
    let chebyshev = DistanceTemplate::new(Moore(1), Metric::Chebyshev, CellSize::UNIT).unwrap();
    assert_eq!(
        chebyshev.distances(),
        &[1.0; 4]
            .iter()
            .chain(&[0.0])
            .chain(&[1.0; 4])
            .copied()
            .collect::<Vec<_>>()[..]
    );
}

#[test]
fn moore_2_distinguishes_euclidean_from_octile() {
    let e = DistanceTemplate::new(Moore(2), Metric::Euclidean, CellSize::UNIT).unwrap();
    let o = DistanceTemplate::new(Moore(2), Metric::Octile, CellSize::UNIT).unwrap();
    assert_eq!(e.distance_at([1, 2]), Some(5f64.sqrt()));
    assert_eq!(o.distance_at([1, 2]), Some(1.0 + S2));
    assert_eq!(o.distance_at([-2, 2]), Some(2.0 * S2));
    assert_eq!(e.distance_at([0, -2]), Some(2.0));
    assert_eq!(e.distances().len(), 25);
}

#[test]
fn rectangular_cells() {
    let cell = CellSize::new(3.0, 4.0).unwrap();
    let e = DistanceTemplate::new(Moore(1), Metric::Euclidean, cell).unwrap();
    assert_eq!(e.distance_at([1, 1]), Some(5.0));
    assert_eq!(e.distance_at([1, 0]), Some(4.0));
    assert_eq!(e.distance_at([0, -1]), Some(3.0));
    let m = DistanceTemplate::new(VonNeumann(2), Metric::Manhattan, cell).unwrap();
    assert_eq!(m.distance_at([1, 1]), Some(7.0));
    assert_eq!(m.distance_at([0, 2]), Some(6.0));
    assert_eq!(m.distance_at([2, 2]), None);
    let c = DistanceTemplate::new(Moore(1), Metric::Chebyshev, cell).unwrap();
    assert_eq!(c.distance_at([1, 1]), Some(4.0));
    let o = DistanceTemplate::new(Moore(2), Metric::Octile, cell).unwrap();
    assert_eq!(o.distance_at([1, 2]), Some(5.0 + 3.0));
    assert_eq!(o.distance_at([2, 1]), Some(5.0 + 4.0));
    assert_eq!(o.min_step(), 3.0);
}

#[test]
fn max_plus_weights_are_negated_distances() {
    let t = DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap();
    let w = t.max_plus::<f64>().unwrap();
    let a = t.weights::<f64>().unwrap();
    for (x, y) in w.weight_values().iter().zip(a.weight_values()) {
        assert_eq!(*x, -*y);
    }
    assert_eq!(a.weight_at(&[1, 1]), Some(S2));
}

#[test]
fn bad_cell_sizes_are_rejected() {
    for (w, h) in [
        (0.0, 1.0),
        (1.0, -1.0),
        (f64::NAN, 1.0),
        (1.0, f64::INFINITY),
    ] {
        let err = CellSize::new(w, h).unwrap_err();
        assert!(matches!(err, TemplateError::InvalidCellSize { .. }));
        assert!(err.to_string().contains("cell size"));
    }
}
