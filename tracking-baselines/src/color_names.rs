//! The colour-names table of OpenCV's KCF (van de Weijer et al. 2009, in the 10-dimensional
//! form of Danelljan et al. 2014): 32768 RGB bins x 10 values, row
//! `R/8 + 32 (G/8) + 1024 (B/8)`.
//!
//! Shipped as `data/color_names_10d.bin` (a little-endian f32 scale, then the values as
//! little-endian i16 times that scale; 655 kB instead of the CSV's 2.9 MB; largest
//! quantisation error 1.2e-5), made by `data/make_color_names.py` from OpenCV's table in
//! `data/color-names-10d.csv.gz` (in the repository, not in the package).

use std::sync::OnceLock;

const PACKED: &[u8] = include_bytes!("../data/color_names_10d.bin");

/// Bins of the table.
pub const BINS: usize = 32768;
/// Values per bin.
pub const DIMS: usize = 10;

/// The table as shipped: `BINS x DIMS` row-major i16 values and the scale that turns them
/// into the table's values (`table()[i] == packed().0[i] as f32 * packed().1`). Half the
/// size of the f32 table, which matters for a lookup per pixel: 655 kB stay in a core's
/// L2 cache where 1.3 MB do not.
pub fn packed() -> (&'static [i16], f32) {
    static TABLE: OnceLock<(Vec<i16>, f32)> = OnceLock::new();
    let (t, s) = TABLE.get_or_init(|| {
        let scale = f32::from_le_bytes([PACKED[0], PACKED[1], PACKED[2], PACKED[3]]);
        let values = PACKED[4..]
            .chunks_exact(2)
            .map(|b| i16::from_le_bytes([b[0], b[1]]))
            .collect();
        (values, scale)
    });
    (t, *s)
}

/// Entries of [`paired`].
pub const PAIRED_LEN: usize = BINS * DIMS / 2;

/// The shipped i16 values two by two: entry `bin * 5 + j` holds dimension `2 j` in its
/// low 16 bits and `2 j + 1` in its high 16 bits (times [`packed`]'s scale). A fixed-size
/// array, so that an index clamped to its length needs no bounds check and a loop of
/// lookups vectorises into gathers, each fetching two dimensions.
pub fn paired() -> &'static [u32; PAIRED_LEN] {
    static TABLE: OnceLock<Box<[u32; PAIRED_LEN]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let (p, _) = packed();
        let v: Vec<u32> = p
            .chunks_exact(2)
            .map(|w| (w[0] as u16 as u32) | ((w[1] as u16 as u32) << 16))
            .collect();
        v.into_boxed_slice()
            .try_into()
            .expect("BINS * DIMS / 2 entries")
    })
}

/// The table, unpacked once, `BINS x DIMS` row-major.
pub fn table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let scale = f32::from_le_bytes([PACKED[0], PACKED[1], PACKED[2], PACKED[3]]);
        PACKED[4..]
            .chunks_exact(2)
            .map(|b| i16::from_le_bytes([b[0], b[1]]) as f32 * scale)
            .collect()
    })
}

/// The table row of an RGB colour.
#[inline]
pub fn index(rgb: [u8; 3]) -> usize {
    (rgb[0] as usize >> 3) + 32 * (rgb[1] as usize >> 3) + 1024 * (rgb[2] as usize >> 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_its_size_and_known_rows() {
        let t = table();
        assert_eq!(t.len(), BINS * DIMS);
        // Rows 0 and 1997 of the reference CSV.
        let row0 = [
            0.45975f32, 0.014802, 0.044289, -0.028193, 0.001151, -0.0050145, 0.34522, 0.018362,
            0.23994, 0.1689,
        ];
        let row1997 = [
            0.0f32,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.5,
            -0.35355,
            0.18464,
        ];
        for (k, want) in [(0usize, row0), (1997, row1997)] {
            for d in 0..DIMS {
                assert!((t[k * DIMS + d] - want[d]).abs() < 2e-5, "row {k} col {d}");
            }
        }
        let (p, scale) = packed();
        assert!(p.iter().zip(t).all(|(&q, &v)| q as f32 * scale == v));
        let pairs = paired();
        for (k, &w) in pairs.iter().enumerate() {
            assert_eq!((w as u16 as i16) as f32 * scale, t[2 * k]);
            assert_eq!(((w >> 16) as u16 as i16) as f32 * scale, t[2 * k + 1]);
        }
        assert_eq!(index([255, 255, 255]), BINS - 1);
        assert_eq!(index([8, 0, 0]), 1);
    }
}
