//! Work split to fit the largest storage binding: arrays larger than the adapter's
//! `max_storage_buffer_binding_size` (128 MiB on lavapipe) live in one buffer each and are
//! bound a range at a time, one dispatch per range. Per-triangle arrays split by triangle
//! ranges; arrays reached through a row pointer (CSR entries, vertex corners) by row ranges.
//! Per-row vectors are bound whole: a mesh whose vertex vectors (8 bytes a vertex) exceed the
//! binding limit gets a typed error.
//!
//! Imports only `gpu::device` (through `super::GpuContext`) and `error`.

use std::ops::Range;

use super::GpuContext;
use crate::error::{GpuError, Result};

/// Environment variable that lowers the binding limit (bytes), to exercise the split path.
pub const MAX_BINDING_ENV: &str = "UNFOLD_GPU_MAX_BINDING";

/// The binding size limit and offset alignment that splits are planned against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest bytes one storage binding may cover.
    pub binding: u64,
    /// Required alignment of a binding's byte offset.
    pub align: u64,
}

impl Limits {
    /// The device's limits, lowered by `UNFOLD_GPU_MAX_BINDING` when set.
    pub fn of(ctx: &GpuContext) -> Limits {
        let device = Limits {
            binding: ctx.limits.max_storage_buffer_binding_size,
            align: (ctx.limits.min_storage_buffer_offset_alignment as u64).max(4),
        };
        match std::env::var(MAX_BINDING_ENV)
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
        {
            Some(b) => device.lowered(b),
            None => device,
        }
    }

    /// The same limits with the binding size capped at `bytes`.
    pub fn lowered(self, bytes: u64) -> Limits {
        Limits {
            binding: self.binding.min(bytes),
            ..self
        }
    }

    /// A typed error unless an array of `bytes` bytes binds whole.
    pub fn check_whole(&self, label: &str, bytes: u64) -> Result<()> {
        if bytes > self.binding {
            return Err(GpuError::OutOfMemory(format!(
                "{label}: {bytes} bytes exceed the largest storage binding ({} bytes); \
                 per-vertex vectors are bound whole",
                self.binding
            ))
            .into());
        }
        Ok(())
    }

    /// Consecutive item ranges covering `0..n` such that an array of `item_bytes` bytes an
    /// item binds within the limit; every range starts at a multiple of `align` items, so the
    /// byte offset is aligned for any item size.
    pub fn by_items(&self, n: u32, item_bytes: u64) -> Result<Vec<Range<u32>>> {
        let fit = self.binding / item_bytes.max(1);
        let chunk = if fit >= n as u64 {
            n.max(1) as u64
        } else {
            fit / self.align * self.align
        };
        if chunk == 0 {
            return Err(GpuError::OutOfMemory(format!(
                "a storage binding of {} bytes cannot hold {} items of {item_bytes} bytes",
                self.binding, self.align
            ))
            .into());
        }
        Ok((0..n.max(1) as u64)
            .step_by(chunk as usize)
            .map(|s| s as u32..((s + chunk).min(n as u64)) as u32)
            .collect())
    }

    /// Consecutive row ranges covering `0..ptr.len()-1` such that the entries
    /// `ptr[r0]..ptr[r1]` (of `entry_bytes` each), bound from `base` (`ptr[r0]` rounded down to
    /// the alignment), fit the limit.
    pub fn by_rows(&self, ptr: &[u32], entry_bytes: u64) -> Result<Vec<RowRange>> {
        let n = ptr.len().saturating_sub(1);
        let step = (self.align / entry_bytes).max(1) as u32;
        let mut out = Vec::new();
        let mut r0 = 0usize;
        while r0 < n || (n == 0 && out.is_empty()) {
            let base = ptr.first().map_or(0, |_| ptr[r0] / step * step);
            let mut r1 = r0;
            while r1 < n && (ptr[r1 + 1] - base) as u64 * entry_bytes <= self.binding {
                r1 += 1;
            }
            if r1 == r0 && n > 0 {
                return Err(GpuError::OutOfMemory(format!(
                    "row {r0}: {} entries of {entry_bytes} bytes exceed the largest storage \
                     binding ({} bytes)",
                    ptr[r0 + 1] - base,
                    self.binding
                ))
                .into());
            }
            out.push(RowRange {
                rows: r0 as u32..r1 as u32,
                base,
                end: if n > 0 { ptr[r1] } else { 0 },
            });
            r0 = r1;
        }
        Ok(out)
    }
}

/// Rows `rows` whose entries lie in `base..end` (the binding starts at entry `base`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RowRange {
    pub rows: Range<u32>,
    pub base: u32,
    pub end: u32,
}

/// `(offset, size)` in bytes of items `r` of `item_bytes` each, clamped to `buffer_bytes` and
/// at least 4 bytes (empty ranges still bind).
pub fn byte_range(r: Range<u32>, item_bytes: u64, buffer_bytes: u64) -> (u64, u64) {
    let off = r.start as u64 * item_bytes;
    let size = ((r.end - r.start) as u64 * item_bytes).max(4);
    (
        off.min(buffer_bytes - 4),
        size.min(buffer_bytes - off.min(buffer_bytes - 4)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim(binding: u64) -> Limits {
        Limits { binding, align: 16 }
    }

    #[test]
    fn item_ranges_cover_everything_aligned_and_within_the_limit() {
        let r = lim(1000).by_items(500, 24).unwrap();
        // 1000 / 24 = 41 items, down to a multiple of 16: 32.
        assert_eq!(r[0], 0..32);
        assert_eq!(r.last().unwrap().end, 500);
        for w in r.windows(2) {
            assert_eq!(w[0].end, w[1].start);
        }
        for x in &r {
            assert_eq!(x.start % 16, 0);
            assert!((x.end - x.start) as u64 * 24 <= 1000);
        }
        assert_eq!(lim(1 << 30).by_items(500, 24).unwrap(), vec![0..500]);
        assert!(lim(100).by_items(500, 24).is_err());
    }

    #[test]
    fn row_ranges_fit_their_entries_from_an_aligned_base() {
        // Rows of 3, 5, 0, 7, 2, 9 entries.
        let mut ptr = vec![0u32];
        for k in [3, 5, 0, 7, 2, 9] {
            ptr.push(ptr.last().unwrap() + k);
        }
        let l = lim(40); // 10 entries of 4 bytes; base rounds down to 4 entries.
        let r = l.by_rows(&ptr, 4).unwrap();
        assert_eq!(r.first().unwrap().rows.start, 0);
        assert_eq!(r.last().unwrap().rows.end, 6);
        for w in r.windows(2) {
            assert_eq!(w[0].rows.end, w[1].rows.start);
        }
        for x in &r {
            assert_eq!(x.base % 4, 0);
            assert!(x.base <= ptr[x.rows.start as usize]);
            assert_eq!(x.end, ptr[x.rows.end as usize]);
            assert!((x.end - x.base) * 4 <= 40);
        }
        // A row longer than the limit is an error naming it.
        let e = Limits {
            binding: 24,
            align: 4,
        }
        .by_rows(&ptr, 4)
        .unwrap_err()
        .to_string();
        assert!(e.contains("row 3"), "{e}");
        assert_eq!(
            lim(1 << 20).by_rows(&ptr, 4).unwrap(),
            vec![RowRange {
                rows: 0..6,
                base: 0,
                end: 26
            }]
        );
    }
}
