//! A 3×5 pixel bitmap font for the legend's numbers: digits, `.`, `-`, `+` and `e`.
//!
//! Imports nothing from the crate.

/// Rows (top first) of a glyph, 3 bits each, most significant bit on the left.
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b001, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        'e' => [0b000, 0b010, 0b111, 0b100, 0b011],
        ' ' => [0; 5],
        _ => return None,
    })
}

/// Width in pixels of `text` at `scale` (glyphs 3 wide, 1 apart, all scaled).
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    (4 * n).saturating_sub(1) * scale
}

/// Height in pixels of a line at `scale`.
pub fn text_height(scale: u32) -> u32 {
    5 * scale
}

/// Calls `put(x, y)` for every set pixel of `text` with its top-left corner at `(x, y)`;
/// characters without a glyph are left blank.
pub fn draw(text: &str, x: i64, y: i64, scale: u32, mut put: impl FnMut(i64, i64)) {
    let s = scale as i64;
    for (i, c) in text.chars().enumerate() {
        let Some(rows) = glyph(c) else { continue };
        let gx = x + i as i64 * 4 * s;
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) != 0 {
                    for dy in 0..s {
                        for dx in 0..s {
                            put(gx + col * s + dx, y + r as i64 * s + dy);
                        }
                    }
                }
            }
        }
    }
}

/// A legend number with 3 significant digits: fixed point for `1e-2 <= |x| < 1e4`, else
/// exponent form (`1.23e-5`).
pub fn label(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-2..1e4).contains(&a) {
        let d = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_have_three_digits() {
        assert_eq!(label(1.4577), "1.46");
        assert_eq!(label(-0.25), "-0.250");
        assert_eq!(label(123.4), "123");
        assert_eq!(label(2.5e-5), "2.50e-5");
        assert_eq!(label(0.0), "0");
    }

    #[test]
    fn glyphs_cover_every_label_character() {
        for s in ["-1.25e-7", "0123456789", "+4.5e12"] {
            assert!(s.chars().all(|c| glyph(c).is_some()), "{s}");
        }
        let mut n = 0;
        draw("1", 0, 0, 2, |x, y| {
            assert!((0..6).contains(&x) && (0..10).contains(&y));
            n += 1;
        });
        // `1` has 8 set cells, each 2×2.
        assert_eq!(n, 32);
        assert_eq!(text_width("12", 2), 14);
    }
}
