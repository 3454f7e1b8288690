//! Small shared helpers: number formatting, atomic writes, Helvetica metrics.

use std::fs;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::ExportError;

/// Formats `v` with at most `decimals` decimals, trailing zeros removed and
/// never `-0` (so equal geometry gives equal bytes). Non-finite values are
/// rejected before they get here; they print as `0` as a last resort.
pub fn format_number(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "0".to_owned();
    }
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    if s == "-0" {
        s = "0".to_owned();
    }
    s
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` whole or not at all: a temporary file in the same
/// folder (so the rename cannot cross file systems), flushed to disk, then
/// renamed over `path`. On any error the temporary file is removed.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io_err = |source| ExportError::Io {
        path: path.to_owned(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "path has no file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = fs::File::create_new(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(io_err)
}

/// Advance widths of Helvetica (from its AFM, 1/1000 em) for ASCII 32..=126.
const HELVETICA: [u16; 95] = [
    278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, // ' '../
    556, 556, 556, 556, 556, 556, 556, 556, 556, 556, // 0-9
    278, 278, 584, 584, 584, 556, 1015, // :;<=>?@
    667, 667, 722, 722, 667, 611, 778, 722, 278, 500, 667, 556, 833, // A-M
    722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667, 667, 611, // N-Z
    278, 278, 278, 469, 556, 333, // [\]^_`
    556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500, 222, 833, // a-m
    556, 556, 556, 556, 333, 500, 278, 556, 500, 722, 500, 500, 500, // n-z
    334, 260, 334, 584, // {|}~
];

/// Helvetica's capital height in em; text heights are capital heights.
pub(crate) const CAP_HEIGHT_EM: f64 = 0.718;

/// Width of `text` set in Helvetica with capital height `height` (same units).
/// Characters outside ASCII count as 0.556 em, the width of a digit.
pub fn text_width(text: &str, height: f64) -> f64 {
    let em: u32 = text
        .chars()
        .map(|c| {
            let i = c as u32;
            if (32..=126).contains(&i) {
                u32::from(HELVETICA[(i - 32) as usize])
            } else {
                556
            }
        })
        .sum();
    f64::from(em) / 1000.0 * height / CAP_HEIGHT_EM
}

/// Offset (along the text's own axes) from the anchor point to the start of
/// the baseline.
pub(crate) fn anchor_offset(anchor: crate::TextAnchor, text: &str, height: f64) -> (f64, f64) {
    use crate::TextAnchor::*;
    let w = text_width(text, height);
    let dx = match anchor {
        BaselineLeft | MiddleLeft => 0.0,
        BaselineCentre | MiddleCentre => -w / 2.0,
        BaselineRight | MiddleRight => -w,
    };
    let dy = match anchor {
        BaselineLeft | BaselineCentre | BaselineRight => 0.0,
        MiddleLeft | MiddleCentre | MiddleRight => -height / 2.0,
    };
    (dx, dy)
}

/// A file-name-safe version of a sheet name (letters, digits, `-`, `_`, `.`).
pub(crate) fn file_stem_safe(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        "sheet".to_owned()
    } else {
        s
    }
}

/// 64-bit FNV-1a; used to derive a content-based PDF file identifier.
pub(crate) fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64 ^ seed;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_trimmed_and_never_negative_zero() {
        assert_eq!(format_number(-0.0, 10), "0");
        assert_eq!(format_number(-1e-12, 10), "0");
        assert_eq!(format_number(2.5, 10), "2.5");
        assert_eq!(format_number(100.0, 10), "100");
        assert_eq!(format_number(1.0 / 3.0, 10), "0.3333333333");
        assert_eq!(format_number(-12.000_000_000_04, 10), "-12");
    }

    #[test]
    fn helvetica_width_matches_afm() {
        // "Hi" = H 722 + i 222 = 944/1000 em; em = height / 0.718.
        let w = text_width("Hi", 0.718);
        assert!((w - 0.944).abs() < 1e-12);
    }

    #[test]
    fn file_stems_are_safe() {
        assert_eq!(file_stem_safe("sheet 1/2"), "sheet_1_2");
        assert_eq!(file_stem_safe(".."), "sheet");
    }
}
