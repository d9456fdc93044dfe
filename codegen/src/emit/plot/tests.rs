//! The plots' unit tests.

use super::*;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("dswmpc_plot_{}_{name}.png", std::process::id()))
}

fn sample_layers() -> Vec<Layer> {
    vec![
        Layer {
            label: "box X".into(),
            vertices: vec![[-2.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-2.0, 1.0]],
            filled: true,
        },
        Layer {
            label: "triangle".into(),
            vertices: vec![[-1.0, -0.5], [1.5, -0.2], [0.0, 0.9]],
            filled: true,
        },
        Layer {
            label: "outline".into(),
            vertices: vec![[-1.5, -0.8], [-0.5, -0.8], [-0.5, 0.2], [-1.5, 0.2]],
            filled: false,
        },
        Layer {
            label: "segment".into(),
            vertices: vec![[-1.8, 0.6], [1.2, -0.9]],
            filled: false,
        },
        Layer {
            label: "x0".into(),
            vertices: vec![[1.6, 0.7]],
            filled: false,
        },
        Layer {
            label: "terminal set".into(),
            vertices: vec![],
            filled: true,
        },
    ]
}

fn png_ok(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).expect("png written");
    assert!(bytes.len() > 5_000, "png too small: {} bytes", bytes.len());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    bytes
}

#[test]
fn plot_sets_writes_deterministic_png() {
    let layers = sample_layers();
    let (a, b) = (tmp("sets_a"), tmp("sets_b"));
    plot_sets(&a, "Sets", "x1", "x2", &layers).unwrap();
    plot_sets(&b, "Sets", "x1", "x2", &layers).unwrap();
    let (ba, bb) = (png_ok(&a), png_ok(&b));
    assert!(ba == bb, "same input gave different bytes");
    assert_eq!(png_size(&ba), (PANEL_W, PANEL_H));
    // A different input gives a different picture.
    plot_sets(&b, "Sets", "x1", "x2", &layers[..2]).unwrap();
    assert!(png_ok(&b) != ba);
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
}

/// Width and height from the PNG header.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn plot_panels_writes_deterministic_png() {
    let layers = sample_layers();
    let panels = vec![
        ("all".to_string(), layers.clone()),
        ("only an empty layer".to_string(), layers[5..].to_vec()),
    ];
    let (a, b) = (tmp("panels_a"), tmp("panels_b"));
    // cols larger than the number of panels is reduced to it.
    plot_panels(&a, "Panels", 5, &panels).unwrap();
    plot_panels(&b, "Panels", 5, &panels).unwrap();
    let (ba, bb) = (png_ok(&a), png_ok(&b));
    assert!(ba == bb, "same input gave different bytes");
    assert_eq!(png_size(&ba), (2 * PANEL_W, PANEL_H + FIGURE_TITLE_H));
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
}

#[test]
fn bad_inputs_are_errors() {
    let p = tmp("bad");
    assert!(plot_panels(&p, "t", 0, &[("a".into(), vec![])]).is_err());
    assert!(plot_panels(&p, "t", 2, &[]).is_err());
    let nan = [Layer {
        label: "nan".into(),
        vertices: vec![[f64::NAN, 0.0]],
        filled: true,
    }];
    assert!(plot_sets(&p, "t", "x", "y", &nan).is_err());
    let svg = std::env::temp_dir().join("dswmpc_plot_bad.svg");
    assert!(plot_sets(&svg, "t", "x", "y", &[]).is_err());
    assert!(!p.exists());
}

#[test]
fn missing_font_error_names_paths_and_package() {
    let tried = vec![
        "/nonexistent/a.ttf".to_string(),
        "/nonexistent/b.ttf".to_string(),
    ];
    let e = super::font::load_font_from(&tried).unwrap_err();
    assert!(e.contains("/nonexistent/a.ttf, /nonexistent/b.ttf"), "{e}");
    assert!(e.contains("fonts-dejavu-core"), "{e}");
}

#[test]
fn ranges_cover_with_margin() {
    let (x, y) = axis_ranges(&sample_layers());
    assert!((x.start + 2.2).abs() < 1e-12 && (x.end - 2.2).abs() < 1e-12);
    assert!((y.start + 1.1).abs() < 1e-12 && (y.end - 1.1).abs() < 1e-12);
    // A single point away from the origin gets a finite, non-empty range.
    let (x, y) = axis_ranges(&[Layer {
        label: "p".into(),
        vertices: vec![[3.0, 0.0]],
        filled: false,
    }]);
    assert!(x.start < 3.0 && x.end > 3.0 && y.start < 0.0 && y.end > 0.0);
    assert_eq!(axis_ranges(&[]), (-1.0..1.0, -1.0..1.0));
}

#[test]
fn tick_labels_distinguish_ticks() {
    let f = TickFormat::for_range(&(-4.4..4.4));
    assert_eq!(
        (f.format(-4.0), f.format(2.5), f.format(0.0)),
        ("-4".into(), "2.5".into(), "0".into())
    );
    let f = TickFormat::for_range(&(-0.0012..0.0021));
    assert_eq!(
        (f.format(0.0015), f.format(-0.0005)),
        ("0.0015".into(), "-0.0005".into())
    );
    let f = TickFormat::for_range(&(4.9999987..5.0000013));
    assert_ne!(f.format(5.0000005), f.format(5.000001));
    let f = TickFormat::for_range(&(-1.2e-6..2.2e-6));
    assert_eq!(
        (f.format(1.5e-6), f.format(-1e-6)),
        ("1.5e-6".into(), "-1e-6".into())
    );
    assert_eq!(f.format(-1e-22), "0");
    let f = TickFormat::for_range(&(1.1e7..3.4e7));
    assert_eq!(f.format(2.5e7), "2.5e7");
}

#[test]
fn legend_wraps() {
    let (places, rows) = legend_layout(&[300, 300, 300], 800);
    assert_eq!(rows, 2);
    assert_eq!(places[0], (0, 0));
    assert_eq!(places[2], (0, 1));
}
