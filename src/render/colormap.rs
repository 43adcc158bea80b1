//! Colours of the UV previews: the chart palette, the two heat maps and the reserved colours.
//!
//! Imports nothing from the crate.
//!
//! Every colour here is opaque sRGB. [`FLIPPED`] (pure magenta) is reserved for flipped
//! triangles: no palette or heat-map colour has a green channel below 40, so none equals it, and
//! neither does any blend of them with the background or the dark edges.

/// Colour of flipped triangles and their markers: pure magenta, used for nothing else.
pub const FLIPPED: [u8; 3] = [255, 0, 255];
/// Background: white.
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
/// Triangle edges, flipped-triangle marker rings and legend text.
pub const INK: [u8; 3] = [25, 25, 25];
/// Triangles whose value is undefined (zero 3D area: no Jacobian).
pub const UNDEFINED: [u8; 3] = [150, 150, 150];

/// Stops of the sequential map (stretch, conformal), at t = 0, 1/4, 1/2, 3/4, 1:
/// blue, teal, green, yellow, red.
pub const SEQUENTIAL: [[u8; 3]; 5] = [
    [40, 60, 160],
    [40, 150, 190],
    [60, 180, 90],
    [240, 200, 40],
    [210, 40, 30],
];

/// Stops of the diverging map (log2 area ratio), at t = 0, 1/2, 1: blue, light grey, red.
pub const DIVERGING: [[u8; 3]; 3] = [[40, 80, 190], [225, 225, 225], [200, 40, 40]];

/// Piecewise-linear interpolation (in sRGB) through equally spaced `stops`; `t` is clamped to
/// [0, 1], NaN gives [`UNDEFINED`].
pub fn ramp(stops: &[[u8; 3]], t: f64) -> [u8; 3] {
    if t.is_nan() || stops.is_empty() {
        return UNDEFINED;
    }
    let n = stops.len() - 1;
    let x = t.clamp(0.0, 1.0) * n as f64;
    let i = (x.floor() as usize).min(n.saturating_sub(1));
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[(i + 1).min(n)]);
    [0, 1, 2].map(|k| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8)
}

/// The sequential heat map at `t ∈ [0, 1]`.
pub fn sequential(t: f64) -> [u8; 3] {
    ramp(&SEQUENTIAL, t)
}

/// The diverging heat map at `t ∈ [0, 1]` (0.5 is the centre).
pub fn diverging(t: f64) -> [u8; 3] {
    ramp(&DIVERGING, t)
}

/// Colour of chart `k`: hues stepped by the golden ratio conjugate (0.618…), so consecutive
/// charts are far apart on the hue circle and no hue repeats; saturation 0.55, value 0.92
/// (HSV), so every channel is at least 0.92·0.45·255 ≈ 105.
pub fn chart_color(k: usize) -> [u8; 3] {
    const PHI: f64 = 0.618_033_988_749_894_9;
    let h = (0.1 + k as f64 * PHI).fract() * 6.0;
    let (s, v) = (0.55, 0.92);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let m = v - c;
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [r, g, b].map(|u| ((u + m) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_middle_are_the_stops() {
        assert_eq!(sequential(0.0), [40, 60, 160]);
        assert_eq!(sequential(0.5), [60, 180, 90]);
        assert_eq!(sequential(1.0), [210, 40, 30]);
        assert_eq!(sequential(7.0), [210, 40, 30]);
        assert_eq!(diverging(0.5), [225, 225, 225]);
        // Halfway between blue (40, 80, 190) and grey (225, 225, 225), by hand.
        assert_eq!(diverging(0.25), [133, 153, 208]);
        assert_eq!(sequential(f64::NAN), UNDEFINED);
    }

    #[test]
    fn no_colour_is_the_flipped_one() {
        for i in 0..=1000 {
            let t = i as f64 / 1000.0;
            assert!(sequential(t)[1] >= 40 && diverging(t)[1] >= 40);
        }
        let mut seen = std::collections::HashSet::new();
        for k in 0..200 {
            let c = chart_color(k);
            assert!(c.iter().all(|&u| u >= 100), "{c:?}");
            assert_ne!(c, BACKGROUND);
            seen.insert(c);
        }
        assert!(seen.len() > 190, "palette repeats: {}", seen.len());
        assert_ne!(chart_color(0), chart_color(1));
    }
}
