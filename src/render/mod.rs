//! UV layout previews: a mesh's UV triangles drawn to an image (tiny-skia, anti-aliased) and
//! written as PNG (crate `png`, RGBA 8-bit).
//!
//! Imports `distortion` (the energy table), `geometry`, `mesh` and `error` only; never `methods`,
//! `atlas`, `gpu` or the CLI.
//!
//! * Domain ([`Domain::Auto`]): the UV square `[0, 1]²` when every UV lies in it (an atlas page),
//!   else the UVs' bounding box, made square around its centre (aspect kept) and widened by 4%.
//!   It maps to a square of `S` pixels at the top of the `N × N` image, `v` up (`v = 0` at the
//!   bottom row, as textures are): `x = x0 + (u − u0)/e · S`, `y = (1 − (v − v0)/e) · S`. Chart
//!   colouring uses the whole image (`S = N`, `x0 = 0`); heat maps keep a legend band of
//!   `B = min(max(N/10, 12), N/2)` rows at the bottom (`S = N − B`, `x0 = B/2`).
//! * Triangles are filled, their edges stroked thin and dark (fainter on dense meshes).
//! * [`Coloring::Chart`]: charts are the connected components of the triangles through shared
//!   UV vertices ([`charts`]), coloured by [`colormap::chart_color`].
//! * Heat maps ([`Heat`]), from the signed singular values `s1 ≥ |s2|` of each triangle's
//!   surface-to-UV Jacobian ([`distortion::triangle_distortion`]), after scaling the map by `c`
//!   so that the total UV area equals the total 3D area (`c² = A_3D / A_UV`), each value read
//!   from the energy table [`distortion::Energy`]:
//!   - stretch: Sander, Snyder, Gortler and Hoppe 2001 L2 stretch
//!     `sqrt((Γ² + γ²)/2)`, `Γ, γ` the singular values of the UV-to-surface map, i.e.
//!     `sqrt((1/(c s1)² + 1/(c s2)²)/2)` (1 for an isometry; as `unfold metrics --atlas`;
//!     [`Energy::L2Stretch`]);
//!   - conformal: `s1/|s2|`, the quasi-conformal distortion (1 for a conformal map;
//!     [`Energy::QuasiConformal`]);
//!   - area: `log2(c² s1 |s2|)`, UV over 3D area on a log scale ([`Energy::Area`]), diverging
//!     map centred on 0.
//!
//!   Over the finite values of the unflipped triangles, the sequential maps span the 2nd to the
//!   98th percentile (nearest rank; the minimum and maximum below 50 triangles), so that a
//!   few extreme triangles do not wash out the map; the diverging one `[−M, M]`, `M` the 98th
//!   percentile of `|value|`. Values beyond the range (collapsed UV triangles: infinite) take the
//!   end colours; triangles of zero 3D area are grey. A colour bar with the range's two end
//!   numbers (and 0 for area) is drawn in the legend band.
//! * Flipped triangles (negative signed UV area, exact test) are pure magenta
//!   ([`colormap::FLIPPED`], used by nothing else) and get a 5×5 px magenta marker with a dark
//!   ring at their centroid, so that sub-pixel flips show too.

pub mod colormap;
pub mod font;

use std::collections::HashSet;
use std::path::Path;

use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::distortion::{self, Energy};
use crate::error::{Error, Result};
use crate::geometry::Frames;
use crate::mesh::{Mesh, io};

/// Default image side in pixels.
pub const DEFAULT_SIZE: u32 = 1024;
/// Smallest image side accepted.
pub const MIN_SIZE: u32 = 16;
/// Largest image side accepted (8192² RGBA is 256 MiB).
pub const MAX_SIZE: u32 = 8192;

/// A per-triangle distortion measure (see the module docs for the formulas).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Heat {
    /// Sander et al. 2001 L2 stretch at equal total area.
    Stretch,
    /// `s1 / |s2|`.
    Conformal,
    /// `log2(c² s1 |s2|)`.
    Area,
}

/// What the triangles' fill colours show.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum Coloring {
    /// One palette colour per chart (connected component in UV).
    #[default]
    Chart,
    /// A heat map with a legend.
    Heat(Heat),
}

/// Which UV rectangle the image shows.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum Domain {
    /// `[0, 1]²` when every UV is inside it, else the bounding box.
    #[default]
    Auto,
    UnitSquare,
    /// The UVs' bounding box, square, widened by 4%.
    BoundingBox,
}

/// Options of [`render_uv`].
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image side in pixels, [`MIN_SIZE`]..=[`MAX_SIZE`].
    pub size: u32,
    pub coloring: Coloring,
    pub domain: Domain,
    /// Stroke the triangle edges.
    pub edges: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: DEFAULT_SIZE,
            coloring: Coloring::Chart,
            domain: Domain::Auto,
            edges: true,
        }
    }
}

/// An opaque RGBA image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// `width · height · 4` bytes, straight (non-premultiplied) RGBA.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The pixel at column `x`, row `y` (row 0 at the top).
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        let p = self.rgba.get(i..i + 4)?;
        Some([p[0], p[1], p[2], p[3]])
    }

    /// Sets a pixel; outside the image nothing happens.
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        if let Some(p) = self.rgba.get_mut(i..i + 4) {
            p.copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }

    fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: [u8; 3]) {
        for yy in y.max(0)..(y + h).min(self.height as i64) {
            for xx in x.max(0)..(x + w).min(self.width as i64) {
                self.put(xx, yy, c);
            }
        }
    }
}

/// Chart of every triangle: connected components through shared vertices, numbered in order of
/// their first triangle.
pub fn charts(mesh: &Mesh) -> Vec<u32> {
    let n = (mesh.triangles.iter().flatten())
        .map(|&v| v as usize + 1)
        .max()
        .unwrap_or(0);
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &mesh.triangles {
        let a = find(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = find(&mut parent, v as usize);
            if a != b {
                parent[b] = a;
            }
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut next = 0u32;
    mesh.triangles
        .iter()
        .map(|t| {
            let r = find(&mut parent, t[0] as usize);
            if id[r] == u32::MAX {
                id[r] = next;
                next += 1;
            }
            id[r]
        })
        .collect()
}

/// Per-triangle values of `heat` (formulas in the module docs); NaN where undefined (zero 3D
/// area, non-finite UVs). Flipped triangles use `|s2|`. `uv` is indexed by vertex.
pub fn triangle_values(mesh: &Mesh, uv: &[[f64; 2]], heat: Heat) -> Vec<f64> {
    let frames = Frames::new(mesh);
    let d = distortion::triangle_distortion(mesh, &frames, uv);
    values_of(&frames, &d, heat)
}

fn values_of(frames: &Frames, d: &distortion::TriangleDistortion, heat: Heat) -> Vec<f64> {
    let ok = |t: usize| !d.degenerate[t] && d.s[t][0].is_finite() && d.s[t][1].is_finite();
    let (mut a3, mut auv) = (0.0, 0.0);
    for t in 0..d.s.len() {
        if ok(t) {
            let a = frames.area.get(t).copied().unwrap_or(0.0);
            a3 += a;
            auv += a * d.s[t][0] * d.s[t][1].abs();
        }
    }
    let c2 = if auv > 0.0 && a3 > 0.0 && (a3 / auv).is_finite() {
        a3 / auv
    } else {
        1.0
    };
    (0..d.s.len())
        .map(|t| {
            if !ok(t) {
                return f64::NAN;
            }
            let (s1, s2) = (d.s[t][0], d.s[t][1].abs());
            match heat {
                Heat::Stretch if s2 == 0.0 => f64::INFINITY,
                // Scaling the map by c divides the squared stretch by c²,
                Heat::Stretch => (Energy::L2Stretch.of(s1, s2) / c2).sqrt(),
                Heat::Conformal if s2 == 0.0 => f64::INFINITY,
                Heat::Conformal => Energy::QuasiConformal.of(s1, s2),
                // and multiplies the area ratio by c².
                Heat::Area => Energy::Area.of(c2 * s1, s2).log2(),
            }
        })
        .collect()
}

fn check_size(n: u32) -> Result<()> {
    if !(MIN_SIZE..=MAX_SIZE).contains(&n) {
        return Err(Error::Invalid(format!(
            "image size must be {MIN_SIZE} to {MAX_SIZE} pixels, got {n}"
        )));
    }
    Ok(())
}

/// Where UV lands in the image.
struct Layout {
    x0: f64,
    side: f64,
    u0: f64,
    v0: f64,
    extent: f64,
    /// Legend band rows at the bottom (0 without a legend).
    band: u32,
}

impl Layout {
    fn new(size: u32, legend: bool, domain: Domain, pts: &[[f64; 2]]) -> Result<Layout> {
        let band = if legend {
            (size / 10).max(12).min(size / 2)
        } else {
            0
        };
        let side = (size - band) as f64;
        let x0 = (band / 2) as f64;
        let finite: Vec<[f64; 2]> = pts
            .iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        let eps = 1e-9;
        let inside = finite
            .iter()
            .all(|p| p.iter().all(|&c| (-eps..=1.0 + eps).contains(&c)));
        let unit = match domain {
            Domain::UnitSquare => true,
            Domain::BoundingBox => finite.is_empty(),
            Domain::Auto => inside,
        };
        let (u0, v0, extent) = if unit {
            (0.0, 0.0, 1.0)
        } else {
            let mut lo = [f64::INFINITY; 2];
            let mut hi = [f64::NEG_INFINITY; 2];
            for p in &finite {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let (du, dv) = (hi[0] - lo[0], hi[1] - lo[1]);
            let e = du.max(dv);
            if !e.is_finite() {
                return Err(Error::Invalid(
                    "the UV coordinates span too large a range to draw".into(),
                ));
            }
            let e = if e > 0.0 { 1.04 * e } else { 1.0 };
            (lo[0] + 0.5 * du - 0.5 * e, lo[1] + 0.5 * dv - 0.5 * e, e)
        };
        Ok(Layout {
            x0,
            side,
            u0,
            v0,
            extent,
            band,
        })
    }

    /// Pixel coordinates of a UV point (`None` if not finite in `f32`).
    fn map(&self, p: [f64; 2]) -> Option<(f32, f32)> {
        let x = self.x0 + (p[0] - self.u0) / self.extent * self.side;
        let y = (1.0 - (p[1] - self.v0) / self.extent) * self.side;
        let (x, y) = (x as f32, y as f32);
        (x.is_finite() && y.is_finite()).then_some((x, y))
    }
}

fn paint(c: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(c[0], c[1], c[2], alpha));
    p.anti_alias = true;
    p
}

/// Draws the UV layout of `mesh` under `uv` (one UV per vertex of `mesh`: use
/// [`io::UvMesh`]'s mesh and UVs for a file read back) as described in the module docs.
///
/// Errors: a size outside [`MIN_SIZE`]..=[`MAX_SIZE`], `uv` not one per vertex, a triangle
/// naming a missing vertex, no triangles, UVs too far apart to draw.
pub fn render_uv(mesh: &Mesh, uv: &[[f64; 2]], opts: &RenderOptions) -> Result<Image> {
    let n = opts.size;
    check_size(n)?;
    if uv.len() != mesh.num_vertices() {
        return Err(Error::Invalid(format!(
            "{} UVs given for a mesh with {} vertices",
            uv.len(),
            mesh.num_vertices()
        )));
    }
    if let Some((t, _)) = (mesh.triangles.iter().enumerate())
        .find(|(_, tri)| tri.iter().any(|&v| v as usize >= uv.len()))
    {
        return Err(Error::Invalid(format!(
            "triangle {t} names a vertex past the {} vertices",
            uv.len()
        )));
    }
    if mesh.triangles.is_empty() {
        return Err(Error::Invalid("the mesh has no triangles to draw".into()));
    }
    let frames = Frames::new(mesh);
    let dist = distortion::triangle_distortion(mesh, &frames, uv);
    let used: Vec<[f64; 2]> = (mesh.triangles.iter().flatten())
        .map(|&v| uv[v as usize])
        .collect();
    let legend = matches!(opts.coloring, Coloring::Heat(_));
    let lay = Layout::new(n, legend, opts.domain, &used)?;

    // Fill colour of every triangle, and the legend's range.
    let nt = mesh.triangles.len();
    let mut legend_range = None;
    let colors: Vec<[u8; 3]> = match opts.coloring {
        Coloring::Chart => charts(mesh)
            .iter()
            .map(|&c| colormap::chart_color(c as usize))
            .collect(),
        Coloring::Heat(h) => {
            let vals = values_of(&frames, &dist, h);
            let mut fin: Vec<f64> = (0..nt)
                .filter(|&t| !dist.flipped[t] && vals[t].is_finite())
                .map(|t| {
                    if h == Heat::Area {
                        vals[t].abs()
                    } else {
                        vals[t]
                    }
                })
                .collect();
            fin.sort_by(f64::total_cmp);
            // Nearest-rank 2nd and 98th percentiles.
            let k = fin.len();
            let lo = fin.get((0.02 * k as f64) as usize).copied();
            let hi = fin
                .get(((0.98 * k as f64).ceil() as usize).max(1) - 1)
                .copied();
            let (lo, hi) = (lo.unwrap_or(f64::INFINITY), hi.unwrap_or(f64::NEG_INFINITY));
            let (lo, hi) = if h == Heat::Area {
                let m = if hi.is_finite() { hi.max(1e-3) } else { 1.0 };
                (-m, m)
            } else if !(lo <= hi) {
                (0.0, 1.0)
            } else if hi - lo <= 1e-9 * lo.abs().max(1.0) {
                let d = (0.05 * lo.abs()).max(1e-6);
                (lo - d, hi + d)
            } else {
                (lo, hi)
            };
            legend_range = Some((h, lo, hi));
            let cmap = |v: f64| {
                let t = (v - lo) / (hi - lo);
                if h == Heat::Area {
                    colormap::diverging(t)
                } else {
                    colormap::sequential(t)
                }
            };
            vals.iter().map(|&v| cmap(v)).collect()
        }
    };

    let mut pm = Pixmap::new(n, n)
        .ok_or_else(|| Error::Invalid(format!("cannot allocate a {n}×{n} image")))?;
    let bg = colormap::BACKGROUND;
    pm.fill(Color::from_rgba8(bg[0], bg[1], bg[2], 255));
    let pts: Vec<Option<(f32, f32)>> = uv.iter().map(|&p| lay.map(p)).collect();
    let corners = |t: usize| -> Option<[(f32, f32); 3]> {
        let tri = mesh.triangles[t];
        Some([
            pts[tri[0] as usize]?,
            pts[tri[1] as usize]?,
            pts[tri[2] as usize]?,
        ])
    };

    // Fills: one path per colour (so a chart has no seams inside), flipped triangles last.
    let key = |t: usize| {
        let c = if dist.flipped[t] {
            colormap::FLIPPED
        } else {
            colors[t]
        };
        (dist.flipped[t], c)
    };
    let mut order: Vec<usize> = (0..nt).collect();
    order.sort_by_key(|&t| key(t));
    let mut px_area = 0.0f64;
    let mut i = 0;
    while i < order.len() {
        let k = key(order[i]);
        let mut pb = PathBuilder::new();
        while i < order.len() && key(order[i]) == k {
            if let Some(c) = corners(order[i]) {
                pb.move_to(c[0].0, c[0].1);
                pb.line_to(c[1].0, c[1].1);
                pb.line_to(c[2].0, c[2].1);
                pb.close();
                let a =
                    (c[1].0 - c[0].0) * (c[2].1 - c[0].1) - (c[2].0 - c[0].0) * (c[1].1 - c[0].1);
                px_area += 0.5 * (a as f64).abs();
            }
            i += 1;
        }
        if let Some(path) = pb.finish() {
            pm.fill_path(
                &path,
                &paint(k.1, 255),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    // Edges, each once; fainter when the mean triangle covers under 32 px².
    if opts.edges {
        let mut seen: HashSet<(u32, u32)> = HashSet::with_capacity(2 * nt);
        let mut pb = PathBuilder::new();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let Some(c) = corners(t) else { continue };
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if seen.insert((a.min(b), a.max(b))) {
                    pb.move_to(c[k].0, c[k].1);
                    pb.line_to(c[(k + 1) % 3].0, c[(k + 1) % 3].1);
                }
            }
        }
        let density = (px_area / nt as f64 / 32.0).clamp(0.15, 1.0);
        let alpha = (200.0 * density).round() as u8;
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width: 1.0,
                ..Stroke::default()
            };
            pm.stroke_path(
                &path,
                &paint(colormap::INK, alpha),
                &stroke,
                Transform::identity(),
                None,
            );
        }
    }

    let mut img = Image {
        width: n,
        height: n,
        rgba: pm.take(),
    };

    // Flipped markers: 5×5 magenta inside a dark 7×7 ring, at the centroid.
    for t in (0..nt).filter(|&t| dist.flipped[t]) {
        let Some(c) = corners(t) else { continue };
        let cx = ((c[0].0 + c[1].0 + c[2].0) / 3.0).floor() as i64;
        let cy = ((c[0].1 + c[1].1 + c[2].1) / 3.0).floor() as i64;
        img.fill_rect(cx - 3, cy - 3, 7, 7, colormap::INK);
        img.fill_rect(cx - 2, cy - 2, 5, 5, colormap::FLIPPED);
    }

    if let Some((h, lo, hi)) = legend_range {
        draw_legend(&mut img, &lay, h, lo, hi);
    }
    Ok(img)
}

/// The colour bar and its numbers in the band below the plot.
fn draw_legend(img: &mut Image, lay: &Layout, h: Heat, lo: f64, hi: f64) {
    let n = img.width as i64;
    let b = lay.band as i64;
    let top = n - b;
    let pad = b / 8;
    let bar_h = (3 * b / 8).max(2);
    let (xa, xb) = (n / 20, n - n / 20);
    for x in xa..xb {
        let t = (x - xa) as f64 / ((xb - 1 - xa).max(1)) as f64;
        let c = if h == Heat::Area {
            colormap::diverging(t)
        } else {
            colormap::sequential(t)
        };
        img.fill_rect(x, top + pad, 1, bar_h, c);
    }
    let ty = top + pad + bar_h + (b / 16).max(1);
    let avail = (n - ty).max(5);
    let (sl, sh) = (font::label(lo), font::label(hi));
    let mut scale = ((3 * b / 8) / 5).clamp(1, avail / 5) as u32;
    while scale > 1
        && (font::text_width(&sl, scale) + font::text_width(&sh, scale)) as i64 + 4 * scale as i64
            > xb - xa
    {
        scale -= 1;
    }
    let ink = colormap::INK;
    let mut put = |x: i64, y: i64| img.put(x, y, ink);
    font::draw(&sl, xa, ty, scale, &mut put);
    font::draw(
        &sh,
        xb - font::text_width(&sh, scale) as i64,
        ty,
        scale,
        &mut put,
    );
    if h == Heat::Area {
        let w = font::text_width("0", scale) as i64;
        font::draw("0", (xa + xb) / 2 - w / 2, ty, scale, &mut put);
    }
}

/// Writes `img` as an 8-bit RGBA PNG, atomically ([`io::atomic_write`]).
pub fn write_png(img: &Image, path: &Path) -> Result<()> {
    let bad = |e: png::EncodingError| Error::io(path, std::io::Error::other(e.to_string()));
    io::atomic_write(path, |w| {
        let mut enc = png::Encoder::new(w, img.width, img.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(bad)?;
        wr.write_image_data(&img.rgba).map_err(bad)?;
        wr.finish().map_err(bad)
    })
}

/// Reads the UVs of an OBJ file (its `vt`), draws them and writes the PNG: `unfold render`.
pub fn render_file(input: &Path, output: &Path, opts: &RenderOptions) -> Result<Image> {
    render_file_with(input, output, opts, &io::LoadOptions::default())
}

/// [`render_file`], the input read under `load` (confinement and limits).
pub fn render_file_with(
    input: &Path,
    output: &Path,
    opts: &RenderOptions,
    load: &io::LoadOptions,
) -> Result<Image> {
    check_size(opts.size)?;
    let mesh = io::load_with(input, load)?;
    let uvm = io::load_uv_mesh(&mesh)?;
    let img = render_uv(&uvm.mesh, &uvm.uv, opts)?;
    write_png(&img, output)?;
    Ok(img)
}
