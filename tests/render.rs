//! UV layout previews: the PNGs are decoded and their pixels checked against hand-made cases.

use assert_cmd::Command;
use std::path::Path;
use unfold::Mesh;
use unfold::render::{Coloring, Domain, Heat, Image, RenderOptions, render_uv, write_png};

const WHITE: [u8; 3] = [255, 255, 255];
const MAGENTA: [u8; 3] = [255, 0, 255];

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Renders, writes the PNG and decodes it again, so every check reads the file.
fn render(mesh: &Mesh, uv: &[[f64; 2]], opts: &RenderOptions) -> Image {
    let img = render_uv(mesh, uv, opts).unwrap();
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("a.png");
    write_png(&img, &p).unwrap();
    let (w, h, rgba) = decode(&p);
    assert_eq!((w, h), (opts.size, opts.size));
    assert_eq!(rgba, img.rgba);
    Image {
        width: w,
        height: h,
        rgba,
    }
}

fn rgb(img: &Image, x: f64, y: f64) -> [u8; 3] {
    let p = img.pixel(x.floor() as u32, y.floor() as u32).unwrap();
    assert_eq!(p[3], 255);
    [p[0], p[1], p[2]]
}

fn count(img: &Image, c: [u8; 3]) -> usize {
    img.rgba
        .chunks(4)
        .filter(|p| p[0] == c[0] && p[1] == c[1] && p[2] == c[2])
        .count()
}

fn opts(size: u32, coloring: Coloring) -> RenderOptions {
    RenderOptions {
        size,
        coloring,
        ..Default::default()
    }
}

/// Separate triangles, one per UV triple, each with 3D positions equal to `3d[i]`.
fn soup(tris3d: &[[[f64; 2]; 3]], uvs: &[[[f64; 2]; 3]]) -> (Mesh, Vec<[f64; 2]>) {
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    let mut uv = Vec::new();
    for (t, u) in tris3d.iter().zip(uvs) {
        let b = pos.len() as u32;
        for k in 0..3 {
            pos.push([t[k][0], t[k][1], 0.0]);
            uv.push(u[k]);
        }
        tris.push([b, b + 1, b + 2]);
    }
    (Mesh::from_triangles(pos, tris).unwrap(), uv)
}

fn centroid(t: &[[f64; 2]; 3]) -> [f64; 2] {
    [
        (t[0][0] + t[1][0] + t[2][0]) / 3.0,
        (t[0][1] + t[1][1] + t[2][1]) / 3.0,
    ]
}

const ALL: [Coloring; 4] = [
    Coloring::Chart,
    Coloring::Heat(Heat::Stretch),
    Coloring::Heat(Heat::Conformal),
    Coloring::Heat(Heat::Area),
];

#[test]
fn the_flipped_colour_shows_exactly_when_a_triangle_is_flipped() {
    let a = [[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]];
    let b = [[0.6, 0.6], [0.9, 0.6], [0.6, 0.9]];
    let b_flipped = [b[0], b[2], b[1]];
    // Sub-pixel (1e-4 UV = 0.026 px at 256 px) triangle near (0.8, 0.2).
    let s = [[0.8, 0.2], [0.8001, 0.2], [0.8, 0.2001]];
    let s_flipped = [s[0], s[2], s[1]];
    let (n, size) = (256.0, 256);
    for coloring in ALL {
        let (m, uv) = soup(&[a, b, s], &[a, b, s]);
        let img = render(&m, &uv, &opts(size, coloring));
        assert_eq!(count(&img, MAGENTA), 0, "{coloring:?}: no flip, no magenta");

        let (m, uv) = soup(&[a, b, s], &[a, b_flipped, s]);
        let img = render(&m, &uv, &opts(size, coloring));
        assert!(count(&img, MAGENTA) > 100, "{coloring:?}");
        if coloring == Coloring::Chart {
            // Unit square over the whole image, v up.
            let c = centroid(&b);
            assert_eq!(rgb(&img, c[0] * n + 10.0, (1.0 - c[1]) * n + 10.0), MAGENTA);
        }

        // Only the sub-pixel triangle flipped: its marker (≥ 5×5 px) is there.
        let (m, uv) = soup(&[a, b, s], &[a, b, s_flipped]);
        let img = render(&m, &uv, &opts(size, coloring));
        let k = count(&img, MAGENTA);
        assert!(k >= 25, "{coloring:?}: {k} magenta pixels");
        if coloring == Coloring::Chart {
            let (cx, cy) = (0.8 * n, (1.0 - 0.2) * n);
            for dy in -2..=2 {
                for dx in -2..=2 {
                    assert_eq!(rgb(&img, cx + dx as f64, cy + dy as f64), MAGENTA);
                }
            }
        }
    }
}

#[test]
fn charts_get_their_own_colours_and_the_rest_is_background() {
    // Triangles 0 and 1 share an edge (one chart); triangle 2 is apart.
    let pos = vec![
        [0.1, 0.1, 0.0],
        [0.45, 0.1, 0.0],
        [0.1, 0.45, 0.0],
        [0.45, 0.45, 0.0],
        [0.55, 0.55, 0.0],
        [0.9, 0.55, 0.0],
        [0.55, 0.9, 0.0],
    ];
    let uv: Vec<[f64; 2]> = pos.iter().map(|p| [p[0], p[1]]).collect();
    let m = Mesh::from_triangles(pos, vec![[0, 1, 2], [1, 3, 2], [4, 5, 6]]).unwrap();
    assert_eq!(unfold::render::charts(&m), vec![0, 0, 1]);
    let n = 200.0;
    let img = render(&m, &uv, &opts(200, Coloring::Chart));
    let at = |u: f64, v: f64| rgb(&img, u * n, (1.0 - v) * n);
    // Interior points of each triangle, > 3 px from their edges.
    let c0 = at(0.2, 0.2);
    let c1 = at(0.37, 0.37);
    let c2 = at(0.65, 0.65);
    assert_eq!(c0, c1, "one chart, one colour");
    assert_ne!(c0, c2, "two charts, two colours");
    for c in [c0, c2] {
        assert_ne!(c, WHITE);
        assert_ne!(c, MAGENTA);
    }
    assert_eq!(c0, unfold::render::colormap::chart_color(0));
    assert_eq!(c2, unfold::render::colormap::chart_color(1));
    for (u, v) in [(0.13, 0.3), (0.3, 0.13), (0.4, 0.2), (0.6, 0.8), (0.8, 0.6)] {
        let want = if u < 0.5 { c0 } else { c2 };
        assert_eq!(at(u, v), want, "({u}, {v})");
    }
    // Background: outside every triangle, and no legend in chart mode.
    for (u, v) in [
        (0.05, 0.05),
        (0.5, 0.5),
        (0.95, 0.95),
        (0.8, 0.3),
        (0.3, 0.8),
    ] {
        assert_eq!(at(u, v), WHITE, "({u}, {v})");
    }
    for y in 192..200 {
        for x in 0..200 {
            assert_eq!(rgb(&img, x as f64, y as f64), WHITE);
        }
    }
}

#[test]
fn v_points_up() {
    let t = [[0.4, 0.85], [0.6, 0.85], [0.5, 0.98]];
    let (m, uv) = soup(&[t], &[t]);
    let img = render(&m, &uv, &opts(100, Coloring::Chart));
    let fill = unfold::render::colormap::chart_color(0);
    // v = 0.85..0.98 is rows 2..15 from the top.
    assert_eq!(rgb(&img, 50.0, 10.0), fill);
    for y in 0..100u32 {
        for x in 0..100u32 {
            let c = rgb(&img, x as f64, y as f64);
            if !(1..=16).contains(&y) {
                assert_eq!(c, WHITE, "({x}, {y})");
            }
        }
    }
}

#[test]
fn uvs_outside_the_unit_square_are_drawn_in_their_bounding_box() {
    let t3 = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let t = [[10.0, 10.0], [20.0, 10.0], [10.0, 20.0]];
    let (m, uv) = soup(&[t3], &[t]);
    let img = render(&m, &uv, &opts(100, Coloring::Chart));
    let fill = unfold::render::colormap::chart_color(0);
    // Square box [9.8, 20.2]² (4% wider), so the triangle covers about half the image.
    let k = count(&img, fill);
    assert!((3800..5200).contains(&k), "{k} pixels");
    assert_eq!(rgb(&img, 10.0, 90.0), fill, "lower left corner");
    assert_eq!(rgb(&img, 90.0, 10.0), WHITE);
    // Asking for the unit square shows nothing of it.
    let o = RenderOptions {
        domain: Domain::UnitSquare,
        ..opts(100, Coloring::Chart)
    };
    let img = render(&m, &uv, &o);
    assert_eq!(count(&img, WHITE), 100 * 100);
}

/// Right triangle with legs `l` at `o`, and its UV image under `diag(sx, sy)` about `o`.
fn scaled(o: [f64; 2], l: f64, sx: f64, sy: f64) -> ([[f64; 2]; 3], [[f64; 2]; 3]) {
    (
        [o, [o[0] + l, o[1]], [o[0], o[1] + l]],
        [o, [o[0] + sx * l, o[1]], [o[0], o[1] + sy * l]],
    )
}

/// Pixel of UV `p` in a heat-map image of side `n`: legend band `b = max(n/10, 12)`, plot
/// side `n − b` from column `b/2`.
fn heat_px(n: u32, p: [f64; 2]) -> (f64, f64) {
    let b = (n / 10).max(12);
    let s = (n - b) as f64;
    ((b / 2) as f64 + p[0] * s, (1.0 - p[1]) * s)
}

#[test]
fn stretch_heat_map_colours_a_known_stretch_and_draws_a_legend() {
    // Area-preserving maps diag(a, 1/a): singular values (a, 1/a), so no rescaling, and L2
    // stretch sqrt((a² + 1/a²)/2): 1 for a = 1, sqrt(4.25/2) for a = 2.
    let s_mid = (4.25f64 / 2.0).sqrt();
    // Third triangle: stretch 2·s_mid − 1, so the a = 2 triangle sits at the middle of the
    // range [1, 2·s_mid − 1]. a² + 1/a² = 2 s², a² = s² + sqrt(s⁴ − 1).
    let s_hi = 2.0 * s_mid - 1.0;
    let a_hi = (s_hi * s_hi + (s_hi.powi(4) - 1.0).sqrt()).sqrt();
    let (t0, u0) = scaled([0.05, 0.7], 0.2, 1.0, 1.0);
    let (t1, u1) = scaled([0.35, 0.7], 0.2, 2.0, 0.5);
    let (t2, u2) = scaled([0.05, 0.1], 0.2, a_hi, 1.0 / a_hi);
    let (m, uv) = soup(&[t0, t1, t2], &[u0, u1, u2]);
    let n = 400;
    let img = render(&m, &uv, &opts(n, Coloring::Heat(Heat::Stretch)));
    let at = |p: [f64; 2]| {
        let (x, y) = heat_px(n, p);
        rgb(&img, x, y)
    };
    // The colour map's stops at t = 0, 1/2, 1 (module docs).
    assert_eq!(at(centroid(&u0)), [40, 60, 160]);
    assert_eq!(at(centroid(&u1)), [60, 180, 90]);
    assert_eq!(at(centroid(&u2)), [210, 40, 30]);
    // The legend band (rows 360..400): both ends of the colour bar and dark text.
    let band = |c: [u8; 3]| {
        (360..400)
            .flat_map(|y| (0..n).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&img, x as f64, y as f64) == c)
            .count()
    };
    assert!(band([40, 60, 160]) > 0 && band([210, 40, 30]) > 0);
    let ink = [25, 25, 25];
    let text = |x0: u32, x1: u32| {
        (375..400)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&img, x as f64, y as f64) == ink)
            .count()
    };
    assert!(text(0, 100) > 10, "min label");
    assert!(text(300, 400) > 10, "max label");
}

#[test]
fn area_heat_map_is_centred_on_zero() {
    // Equal 3D areas A; UV scaled by 2 (area 4A) and by 1/2 (area A/4). At equal total area
    // c² = 2A / 4.25A, so the values are log2(8/4.25) and log2(0.5/4.25).
    let (t0, u0) = scaled([0.05, 0.55], 0.15, 2.0, 2.0);
    let (t1, u1) = scaled([0.6, 0.2], 0.15, 0.5, 0.5);
    let (m, uv) = soup(&[t0, t1], &[u0, u1]);
    let n = 300;
    let img = render(&m, &uv, &opts(n, Coloring::Heat(Heat::Area)));
    let at = |p: [f64; 2]| {
        let (x, y) = heat_px(n, p);
        rgb(&img, x, y)
    };
    let big = (8.0f64 / 4.25).log2();
    let small = (0.5f64 / 4.25).log2();
    let m_abs = small.abs();
    // The shrunk triangle is the range's negative end: blue.
    assert_eq!(at(centroid(&u1)), [40, 80, 190]);
    // The grown one: between grey (225,225,225) at 0 and red (200,40,40) at +M.
    let f = big / m_abs;
    let want = [
        225.0 + (200.0 - 225.0) * f,
        225.0 + (40.0 - 225.0) * f,
        225.0 + (40.0 - 225.0) * f,
    ];
    let got = at(centroid(&u0));
    for k in 0..3 {
        assert!(
            (got[k] as f64 - want[k]).abs() <= 1.0,
            "{got:?} vs {want:?}"
        );
    }
}

#[test]
fn bad_options_and_paths_are_errors() {
    let t = [[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]];
    let (m, uv) = soup(&[t], &[t]);
    for size in [0, 15, 8193, 100_000] {
        let e = render_uv(&m, &uv, &opts(size, Coloring::Chart)).unwrap_err();
        assert!(matches!(e, unfold::Error::Invalid(_)), "{e}");
    }
    let e = render_uv(&m, &uv[..2], &opts(64, Coloring::Chart)).unwrap_err();
    assert!(matches!(e, unfold::Error::Invalid(_)), "{e}");
    let img = render_uv(&m, &uv, &opts(64, Coloring::Chart)).unwrap();
    let d = tempfile::tempdir().unwrap();
    let e = write_png(&img, &d.path().join("no/such/dir/a.png")).unwrap_err();
    assert!(matches!(e, unfold::Error::Io { .. }), "{e}");
    // NaN UVs are skipped, not drawn or fatal.
    let nan = vec![[f64::NAN, 0.5], [0.4, 0.1], [0.1, 0.4]];
    let img = render_uv(&m, &nan, &opts(64, Coloring::Heat(Heat::Stretch))).unwrap();
    assert_eq!(img.rgba.len(), 64 * 64 * 4);
}

// --------------------------------------------------------------------------------------------
// Command line
// --------------------------------------------------------------------------------------------

fn unfold() -> Command {
    Command::cargo_bin("unfold").unwrap()
}

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/bff_spothead.obj");

const SQUARE_UV: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";

fn non_white(path: &Path) -> usize {
    let (_, _, rgba) = decode(path);
    rgba.chunks(4).filter(|p| p[..3] != WHITE).count()
}

#[test]
fn cli_render_writes_a_png_of_the_requested_size() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("sq.obj");
    std::fs::write(&input, SQUARE_UV).unwrap();
    for color in ["chart", "stretch", "conformal", "area"] {
        let out = d.path().join(format!("{color}.png"));
        unfold()
            .arg("render")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--size", "96", "--color", color])
            .assert()
            .success();
        let (w, h, _) = decode(&out);
        assert_eq!((w, h), (96, 96));
        assert!(non_white(&out) > 96 * 96 / 3, "{color}");
    }
}

#[test]
fn cli_render_rejects_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.png");
    // No texture coordinates.
    let run = unfold()
        .arg("render")
        .arg(DEMO)
        .arg("-o")
        .arg(&out)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&run.get_output().stderr).to_string();
    assert!(
        err.contains("bff_spothead.obj") && err.contains("vt"),
        "{err}"
    );
    let input = d.path().join("sq.obj");
    std::fs::write(&input, SQUARE_UV).unwrap();
    for size in ["0", "100000"] {
        let run = unfold()
            .arg("render")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--size", size])
            .assert()
            .failure();
        let err = String::from_utf8_lossy(&run.get_output().stderr).to_string();
        assert!(err.contains("size"), "{err}");
    }
    let run = unfold()
        .arg("render")
        .arg(d.path().join("missing.obj"))
        .arg("-o")
        .arg(&out)
        .assert()
        .failure();
    assert!(!run.get_output().stderr.is_empty());
    unfold()
        .arg("render")
        .arg(&input)
        .arg("-o")
        .arg(d.path().join("no/dir/o.png"))
        .assert()
        .failure();
    assert!(!out.exists());
}

#[test]
fn cli_param_and_atlas_previews() {
    let d = tempfile::tempdir().unwrap();
    // Runs `unfold ARGS DEMO ... -o NAME.obj --preview NAME.png`; the mesh is written and the
    // preview is a full-size, mostly drawn PNG, returned as (OBJ path, RGBA).
    let run = |args: &[&str], name: &str| {
        let (obj, png) = (
            d.path().join(format!("{name}.obj")),
            d.path().join(format!("{name}.png")),
        );
        unfold()
            .args(args)
            .args(["--quiet", "-o"])
            .arg(&obj)
            .arg("--preview")
            .arg(&png)
            .assert()
            .success();
        assert!(obj.is_file());
        let (w, h, rgba) = decode(&png);
        assert_eq!((w, h), (1024, 1024));
        assert!(non_white(&png) > 100_000);
        (obj, rgba)
    };
    let (obj, _) = run(
        &["param", DEMO, "--method", "lscm", "--backend", "cpu"],
        "p",
    );
    // The written mesh renders from the file too.
    let again = d.path().join("again.png");
    unfold()
        .arg("render")
        .arg(&obj)
        .arg("-o")
        .arg(&again)
        .args(["--size", "128"])
        .assert()
        .success();
    assert_eq!(decode(&again).0, 128);

    let (_, rgba) = run(&["atlas", DEMO, "--method", "lscm"], "a");
    // No flips in the atlas, so no magenta.
    assert!(!rgba.chunks(4).any(|p| p[..3] == MAGENTA));
}

#[test]
fn a_few_extreme_triangles_do_not_set_the_heat_range() {
    // 100 isometric triangles and one stretched by diag(1.5, 1/1.5): the 98th percentile of the
    // stretch is 1, so the range is widened around 1 (the isometric ones at its middle) and the
    // outlier takes the top colour. Plain min/max would make the isometric ones the bottom colour.
    let mut t3 = Vec::new();
    let mut uvs = Vec::new();
    for i in 0..101 {
        let o = [0.02 + 0.09 * (i % 11) as f64, 0.02 + 0.09 * (i / 11) as f64];
        let a = if i == 100 { 1.5 } else { 1.0 };
        let (t, u) = scaled(o, 0.055, a, 1.0 / a);
        t3.push(t);
        uvs.push(u);
    }
    let (m, uv) = soup(&t3, &uvs);
    let n = 600;
    let img = render(&m, &uv, &opts(n, Coloring::Heat(Heat::Stretch)));
    let at = |p: [f64; 2]| {
        let (x, y) = heat_px(n, p);
        rgb(&img, x, y)
    };
    assert_eq!(at(centroid(&uvs[0])), [60, 180, 90]);
    assert_eq!(at(centroid(&uvs[57])), [60, 180, 90]);
    assert_eq!(at(centroid(&uvs[100])), [210, 40, 30]);
}

#[test]
fn far_away_uvs_in_the_unit_square_domain_do_not_break_the_render() {
    let t = [[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]];
    let (m, mut uv) = soup(&[t, t], &[t, t]);
    uv[3] = [1e300, 0.5];
    let o = RenderOptions {
        domain: Domain::UnitSquare,
        ..opts(64, Coloring::Heat(Heat::Conformal))
    };
    let img = render(&m, &uv, &o);
    assert!(count(&img, WHITE) > 64 * 64 / 2);
}
