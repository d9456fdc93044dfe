use dswmpc_codegen::poly::Polytope;
use nalgebra::DMatrix;

#[test]
fn box_ops() {
    let a = Polytope::from_box(&[-1.0, -2.0], &[1.0, 2.0]);
    let b = Polytope::from_box(&[-0.5, -0.5], &[0.5, 0.5]);
    assert!((a.support(&[1.0, 1.0]) - 3.0).abs() < 1e-7);
    let s = a.minkowski(&b);
    assert!((s.support(&[1.0, 0.0]) - 1.5).abs() < 1e-7);
    assert!((s.support(&[0.0, -1.0]) - 2.5).abs() < 1e-7);
    assert_eq!(s.len(), 4);
    let d = a.pontryagin(&b);
    assert!((d.support(&[1.0, 0.0]) - 0.5).abs() < 1e-7);
    let (c, r) = d.chebyshev().unwrap();
    assert!((r - 0.5).abs() < 1e-7, "{c:?} {r}");
    let v = a.vertices();
    assert_eq!(v.len(), 4);
    // 3-D Minkowski through the lift
    let a3 = Polytope::from_box(&[-1.0; 3], &[1.0; 3]);
    let b3 = Polytope::from_box(&[0.0; 3], &[1.0, 2.0, 3.0]);
    let s3 = a3.minkowski(&b3);
    assert_eq!(s3.len(), 6);
    assert!((s3.support(&[0.0, 0.0, 1.0]) - 4.0).abs() < 1e-7);
    // rotation image
    let m = DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]);
    let im = a.image(&m);
    assert!((im.support(&[1.0, 0.0]) - 2.0).abs() < 1e-7);
    // singular image: a segment
    let p = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    let seg = a.image(&p);
    assert!((seg.support(&[1.0, 1.0]) - 1.0).abs() < 1e-7, "{seg:?}");
    let sum = seg.minkowski(&b);
    assert!((sum.support(&[1.0, 0.0]) - 1.5).abs() < 1e-7);
    assert!((sum.support(&[0.0, 1.0]) - 0.5).abs() < 1e-7);
}
