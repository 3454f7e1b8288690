//! Checks of a sheet job that catch what is almost surely not what was meant: a part
//! that fits no stock sheet (found before nesting, so the run stops at once with the
//! fix), and, after nesting, warnings for a layout that buys far more than it uses
//! (a missing unit, a sheet of a kilometre, panels in one row per sheet).
//!
//! The warnings are plain sentences for the console and the manifest (`warnings` of
//! `fab.sheets`); each names the numbers that triggered it and what to change.

use cpmesh_fab::{FlatPart, Layout, LayoutStats, SheetSpec, StockSheet};

/// Below this share of the bought area in parts, a layout is reported: trade nesting of
/// triangles reaches 70–85 %, so under half the money goes to offcut.
pub const LOW_BOUGHT_USE: f64 = 0.5;

/// No trade sheet (metal, plywood, acrylic, composite panel) is longer than about 4 m;
/// a stock side beyond 10 m is a unit slip (a bare number in a metre project, say).
pub const LARGEST_TRADE_SHEET_MM: f64 = 10_000.0;

/// Spacing above this share of the median part's shorter side is not a kerf: a cutting
/// gap is a few millimetres next to parts of a metre.
pub const SPACING_SHARE_OF_PART: f64 = 0.1;

/// A median part below this share of the usable sheet area is a scale slip (a 2 mm
/// panel on a 3 x 1.5 m sheet), not a job.
pub const TINY_PART_SHARE: f64 = 1.0 / 2000.0;

/// A median part above this share of the usable sheet area leaves one or two parts
/// per sheet and the rest offcut.
pub const HUGE_PART_SHARE: f64 = 0.35;

/// Sampled turns for the fit check, over a quarter turn (a box turned by 90° is the
/// same box on its side, which the check tries too): 0.25° steps.
const FIT_STEPS: usize = 360;

/// Slack of the fit check: a part within 0.5 % of a usable size counts as fitting, so
/// the sampling of turns never refuses a part the nester can place; the nester has
/// the last word.
const FIT_SLACK: f64 = 1.005;

/// Characters per line of a warning on the PDF summary page (its text is not wrapped
/// by the PDF writer): about what an A4 landscape page holds at the summary's size.
const SUMMARY_LINE_CHARS: usize = 150;

/// The summary page's warning lines: `Warnings: none`, or a heading and each warning
/// as `[stage] message`, wrapped at words to [`SUMMARY_LINE_CHARS`] with the
/// continuation lines indented.
pub fn summary_warning_lines(warnings: &[(String, String)]) -> Vec<String> {
    if warnings.is_empty() {
        return vec!["Warnings: none".into()];
    }
    let mut lines = vec![format!("Warnings ({}):", warnings.len())];
    for (stage, w) in warnings {
        let mut line = format!("- [{stage}]");
        let w = in_pdf_font(w);
        for word in w.split_whitespace() {
            if line.chars().count() + 1 + word.chars().count() > SUMMARY_LINE_CHARS
                && line.trim_start().len() > 2
            {
                lines.push(std::mem::replace(&mut line, "   ".into()));
            }
            line.push(' ');
            line.push_str(word);
        }
        lines.push(line);
    }
    lines
}

/// The PDF's built-in Helvetica has no Φ, ∂, δ, λ, arrows or ≤ (they print as "?"):
/// the warnings' symbols in words.
fn in_pdf_font(text: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("∂Φ", "the surface's boundary"),
        ("Φ", "the surface"),
        ("δ_bp", "delta_bp"),
        ("δ", "delta"),
        ("λ", "lambda"),
        ("→", "->"),
        ("≤", "<="),
        ("≥", ">="),
        ("≈", "~"),
    ];
    WORDS
        .iter()
        .fold(text.to_string(), |t, (from, to)| t.replace(from, to))
}

/// The axis-aligned extents of `outline` turned by `angle` (radians).
fn extents_at(outline: &[[f64; 2]], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in outline {
        let q = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    [hi[0] - lo[0], hi[1] - lo[1]]
}

/// The part's extents in the turn with the smallest longer side (the best chance to fit
/// a sheet), among the sampled turns and the turns that lay an edge along x.
fn best_extents(outline: &[[f64; 2]], allow_rotation: bool) -> [f64; 2] {
    if !allow_rotation {
        return extents_at(outline, 0.0);
    }
    let mut angles: Vec<f64> = (0..FIT_STEPS)
        .map(|i| i as f64 * std::f64::consts::FRAC_PI_2 / FIT_STEPS as f64)
        .collect();
    for (i, a) in outline.iter().enumerate() {
        let b = outline[(i + 1) % outline.len()];
        angles.push(-(b[1] - a[1]).atan2(b[0] - a[0]));
    }
    angles
        .into_iter()
        .map(|a| extents_at(outline, a))
        .min_by(|x, y| x[0].max(x[1]).total_cmp(&y[0].max(y[1])))
        .unwrap_or([0.0, 0.0])
}

/// Does `outline` fit inside `usable` (width, height) in some sampled turn?
fn fits(outline: &[[f64; 2]], usable: [f64; 2], allow_rotation: bool) -> bool {
    let ok = |e: [f64; 2]| e[0] <= usable[0] * FIT_SLACK && e[1] <= usable[1] * FIT_SLACK;
    if !allow_rotation {
        return ok(extents_at(outline, 0.0));
    }
    let steps = (0..FIT_STEPS).map(|i| i as f64 * std::f64::consts::FRAC_PI_2 / FIT_STEPS as f64);
    let edges = outline.iter().enumerate().map(|(i, a)| {
        let b = outline[(i + 1) % outline.len()];
        -(b[1] - a[1]).atan2(b[0] - a[0])
    });
    steps.chain(edges).any(|a| {
        let e = extents_at(outline, a);
        ok(e) || ok([e[1], e[0]])
    })
}

/// The usable (inside the margins) sizes of the sheets a job may use.
fn usable_sizes(spec: &SheetSpec, stock: &[StockSheet]) -> Vec<[f64; 2]> {
    let sizes: Vec<[f64; 2]> = if stock.is_empty() {
        vec![[spec.width, spec.height]]
    } else {
        stock.iter().map(|s| [s.width, s.height]).collect()
    };
    sizes
        .into_iter()
        .map(|[w, h]| [w - 2.0 * spec.margin, h - 2.0 * spec.margin])
        .collect()
}

/// Every part that fits no stock sheet inside its margins, found before nesting (`len`
/// writes a model length with its unit, `"2.908 m"`): `Err`
/// names them (the first few, and how many), the largest at its best turn, the largest
/// usable sheet, and the two fixes.
pub fn check_parts_fit(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    len: &dyn Fn(f64) -> String,
) -> Result<(), String> {
    let usable = usable_sizes(spec, stock);
    let too_large: Vec<&FlatPart> = parts
        .iter()
        .filter(|p| {
            p.outline.len() >= 3
                && !usable
                    .iter()
                    .any(|&u| fits(&p.outline, u, spec.rotation.any_angle()))
        })
        .collect();
    if too_large.is_empty() {
        return Ok(());
    }
    let extents: Vec<[f64; 2]> = too_large
        .iter()
        .map(|p| best_extents(&p.outline, spec.rotation.any_angle()))
        .collect();
    let (worst, e) = too_large
        .iter()
        .zip(&extents)
        .max_by(|a, b| a.1[0].max(a.1[1]).total_cmp(&b.1[0].max(b.1[1])))
        .expect("not empty");
    let largest = usable
        .iter()
        .copied()
        .max_by(|a, b| (a[0] * a[1]).total_cmp(&(b[0] * b[1])))
        .unwrap_or([0.0, 0.0]);
    let names: Vec<&str> = too_large.iter().take(8).map(|p| p.id.as_str()).collect();
    let more = if too_large.len() > names.len() {
        format!(", … ({} in all)", too_large.len())
    } else {
        String::new()
    };
    let (long, short) = (e[0].max(e[1]), e[0].min(e[1]));
    Err(format!(
        "{} of {} parts fit no stock sheet inside its margins: {}{more}; the largest, {}, is {} x {} at its best turn, the largest usable sheet area is {} x {} (sheet less 2 × margin {}). Fix: a smaller edge length in mesh.remesh (the panels grow in the solve; see the size report of cp.optimize), or a larger stock format in `stock` (e.g. \"4000 x 2000 mm\"), or a smaller margin",
        too_large.len(),
        parts.len(),
        names.join(", "),
        worst.id,
        len(long),
        len(short),
        len(largest[0]),
        len(largest[1]),
        len(spec.margin),
    ))
}

/// The median of `v` (sorted in place); 0 for an empty list.
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Does every part on `sheet` lie in one row: one line across the row direction that
/// meets all of them?
fn one_row(layout: &Layout, parts: &[FlatPart], sheet: usize) -> Option<bool> {
    let mut lo = [f64::NEG_INFINITY; 2];
    let mut hi = [f64::INFINITY; 2];
    let mut n = 0;
    for i in layout.parts_on_sheet(sheet) {
        n += 1;
        let o = layout.placed_outline(&parts[i], i);
        for k in 0..2 {
            let a = o.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let b = o.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            lo[k] = lo[k].max(a);
            hi[k] = hi[k].min(b);
        }
    }
    // Two parts side by side are not yet a pattern.
    (n >= 3).then(|| lo[0] <= hi[0] || lo[1] <= hi[1])
}

/// Warnings for a finished layout; empty when nothing looks wrong. `model_mm` is how
/// many millimetres a model unit is (the sheet-size check is in real sizes).
pub fn sanity_warnings(
    layout: &Layout,
    parts: &[FlatPart],
    stats: &LayoutStats,
    model_mm: f64,
    len: &dyn Fn(f64) -> String,
) -> Vec<String> {
    let mut out = Vec::new();
    if parts.is_empty() || layout.sheets == 0 {
        return out;
    }
    let spec = &layout.spec;
    let mut sizes = layout.sheet_sizes.clone();
    sizes.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    sizes.dedup();
    let pct = |v: f64| format!("{:.1} %", 100.0 * v);
    let size_text = |s: &[f64; 2]| format!("{} x {}", len(s[0]), len(s[1]));

    for s in &sizes {
        if s[0].max(s[1]) * model_mm > LARGEST_TRADE_SHEET_MM {
            out.push(format!(
                "a sheet of {} is larger than any trade sheet (the largest are about 4 x 2 m): is a unit missing? A stock size or sheet_width written as a bare number is in model units",
                size_text(s)
            ));
        }
    }
    let mut shorter: Vec<f64> = Vec::new();
    let mut longer: Vec<f64> = Vec::new();
    let mut areas: Vec<f64> = Vec::new();
    for p in parts {
        let e = best_extents(&p.outline, spec.rotation.any_angle());
        shorter.push(e[0].min(e[1]));
        longer.push(e[0].max(e[1]));
        areas.push(e[0] * e[1]);
    }
    let (med_short, med_long, med_area) = (
        median(&mut shorter),
        median(&mut longer),
        median(&mut areas),
    );
    let usable = |s: &[f64; 2]| (s[0] - 2.0 * spec.margin) * (s[1] - 2.0 * spec.margin);
    let largest = sizes
        .iter()
        .copied()
        .max_by(|a, b| (a[0] * a[1]).total_cmp(&(b[0] * b[1])))
        .expect("a sheet");
    if spec.spacing > SPACING_SHARE_OF_PART * med_short && med_short > 0.0 {
        out.push(format!(
            "spacing {} is {} of the median part's shorter side ({}): a kerf is a few millimetres; is a unit missing (spacing = \"3 mm\")?",
            len(spec.spacing),
            pct(spec.spacing / med_short),
            len(med_short)
        ));
    }
    if med_area < TINY_PART_SHARE * usable(&largest) {
        out.push(format!(
            "the parts are much smaller than the stock: the median part is {} x {} on sheets of {} ({:.0} of them would fill one): is the model's unit or scale wrong?",
            len(med_long),
            len(med_short),
            size_text(&largest),
            usable(&largest) / med_area.max(f64::MIN_POSITIVE)
        ));
    }
    if med_area > HUGE_PART_SHARE * usable(&largest) {
        out.push(format!(
            "the parts are about as large as the stock: the median part is {} x {} on sheets of {} ({:.1} parts per sheet on average): smaller panels (edge length) or a larger stock format would waste less",
            len(med_long),
            len(med_short),
            size_text(&largest),
            parts.len() as f64 / layout.sheets as f64
        ));
    }
    let rows: Vec<bool> = (0..layout.sheets)
        .filter_map(|s| one_row(layout, parts, s))
        .collect();
    let single = rows.iter().filter(|r| **r).count();
    if !rows.is_empty() && single * 2 > rows.len() {
        out.push(format!(
            "the parts lie in one row on {single} of {} sheets: the sheets' usable width across the rows ({}) holds one part ({} median): a wider stock format, or panels small enough for two rows (edge length about half the usable width), would use the sheets better",
            rows.len(),
            len((largest[0].min(largest[1])) - 2.0 * spec.margin),
            len(med_short)
        ));
    }
    if stats.bought_material_use < LOW_BOUGHT_USE {
        out.push(format!(
            "only {} of the bought sheet area is parts ({} sheets for {} parts): check the part sizes against the stock, the spacing and the margin",
            pct(stats.bought_material_use),
            stats.sheets,
            stats.parts
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    /// Every warning reaches the summary with its stage, wrapped at words within the
    /// line length (no word lost or split); none gives one line that says so.
    #[test]
    fn summary_lists_every_warning_wrapped() {
        assert_eq!(summary_warning_lines(&[]), vec!["Warnings: none"]);
        let long = "word ".repeat(100);
        let w = vec![
            ("cp".to_string(), long.trim().to_string()),
            (
                "sheets".to_string(),
                "only 41.0 % of the bought sheet area is parts".to_string(),
            ),
        ];
        let lines = summary_warning_lines(&w);
        assert_eq!(lines[0], "Warnings (2):");
        assert!(lines[1].starts_with("- [cp] word"));
        assert!(
            lines
                .iter()
                .all(|l| l.chars().count() <= SUMMARY_LINE_CHARS),
            "{lines:?}"
        );
        let words: usize = lines[1..lines.len() - 1]
            .iter()
            .map(|l| l.split_whitespace().filter(|x| *x == "word").count())
            .sum();
        assert_eq!(words, 100);
        assert_eq!(
            lines.last().unwrap(),
            "- [sheets] only 41.0 % of the bought sheet area is parts"
        );
        // Symbols the PDF font lacks are written out.
        let symbols = summary_warning_lines(&[(
            "cp".to_string(),
            "a point of ∂Φ is 0.4 m from the result; Φ → mesh ≤ 1 %, δ_bp ≈ 1e-15".to_string(),
        )]);
        assert_eq!(
            symbols[1],
            "- [cp] a point of the surface's boundary is 0.4 m from the result; the surface -> mesh <= 1 %, delta_bp ~ 1e-15"
        );
    }

    use super::*;

    fn tri(id: &str, a: f64, b: f64) -> FlatPart {
        FlatPart {
            id: id.into(),
            kind: "panel".into(),
            outline: vec![[0.0, 0.0], [a, 0.0], [0.0, b]],
            engrave_circles: Vec::new(),
            engrave_lines: Vec::new(),
            drill_marks: Vec::new(),
            flatness_error: 0.0,
            arcs: Vec::new(),
        }
    }

    fn spec(w: f64, h: f64) -> SheetSpec {
        SheetSpec {
            width: w,
            height: h,
            margin: 10.0,
            spacing: 3.0,
            rotation: cpmesh_fab::Rotation::Any,
        }
    }

    fn mm(x: f64) -> String {
        format!("{x} mm")
    }

    /// A right triangle with legs 2900 and 2800 mm is 2900 x 2800 upright and
    /// 4031 x 2014 with its hypotenuse along x: no turn fits the 2980 x 1480 inside a
    /// 3000 x 1500 sheet, so the check names it (and not the small part) with the fix;
    /// a 4000 x 3000 stock (3980 x 2980 usable) holds it upright.
    #[test]
    fn a_part_larger_than_every_sheet_is_named_with_the_fix() {
        let parts = vec![tri("P001", 500.0, 400.0), tri("P199", 2900.0, 2800.0)];
        let e = check_parts_fit(&parts, &spec(3000.0, 1500.0), &[], &mm).unwrap_err();
        assert!(e.starts_with("1 of 2 parts"), "{e}");
        assert!(e.contains("P199") && !e.contains("P001"), "{e}");
        assert!(
            e.contains("smaller edge length") && e.contains("larger stock"),
            "{e}"
        );
        let big = [StockSheet {
            width: 4000.0,
            height: 3000.0,
            count: None,
        }];
        check_parts_fit(&parts, &spec(3000.0, 1500.0), &big, &mm).unwrap();
    }

    /// A right triangle with legs of 1400 needs 1400 x 1400 upright, and 1979.9 x 989.95
    /// with its hypotenuse along x (an edge-aligned turn the check always tries).
    #[test]
    fn the_fit_check_turns_parts() {
        let p = tri("P1", 1400.0, 1400.0);
        // Upright it needs 1400 x 1400.
        assert!(!fits(&p.outline, [1480.0, 1300.0], false));
        assert!(fits(&p.outline, [1480.0, 1480.0], false));
        // Turned 45°: 1979.9 x 989.95.
        assert!(fits(&p.outline, [1990.0, 995.0], true));
        assert!(!fits(&p.outline, [1990.0, 900.0], true));
        let e = best_extents(&p.outline, true);
        assert!((e[0].max(e[1]) - 1400.0).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(&mut []), 0.0);
    }
}
