//! Fabrication stages: the CP mesh's flat panels and the nested cut sheets.
//!
//! * `fab.panels` — input `mesh` (cp_mesh, a [`cpmesh_cp::CpMesh`]); output `panels`
//!   (parts, a [`cpmesh_fab::PartSet`]): one exactly flattened panel per triangle,
//!   ids `P001`, ... in face order (padded to the face count), incircle engraved, drill mark at the node axis.
//!   Files `panels.obj` (one group per part id), `panels_3d.dxf` (3DFACEs, every part
//!   id as a TEXT on layer ID in its panel) and `panels.csv`.
//! * `fab.sheets` — input `parts`, a list of any number of part sets
//!   ([`cpmesh_fab::PartSet`]) nested together, and `reports`, a list of tables
//!   ([`cpmesh_fab::Report`]) printed as PDF pages; output `sheets` ([`CutSheets`]).
//!   Files `sheets/sheet_1.dxf`, ... (numbers padded to the sheet count),
//!   `cut_sheets.pdf` and `parts.csv`. The PDF in reading order: the cover (job, date,
//!   revision, units, material, thickness, sheets to buy), the summary, the sheet
//!   list, the key plan (figures of [`cpmesh_fab::FigureRole::KeyPlan`]; printed once
//!   per job: a later `fab.sheets` stage given the same key plan prints a page that
//!   names the PDF it is in), a page per sheet with its title block (stock size,
//!   material, thickness, sheet n of N, date, revision), then each report's charts and
//!   tables. In the config:
//!
//!   ```toml
//!   inputs = { parts = ["panels", "beams.plates"], reports = ["beams.report", "angles.report"] }
//!   ```
//!
//!   Unnamed, `parts` takes the most recent earlier part set and `reports` is empty.
//!   The older single slots `more_parts` and `report_1` .. `report_4` still work
//!   (each adds one more set or report; optional slots are filled only when the
//!   config names them).
//!
//! If two slots name the same artifact, `fab.sheets` uses it once.
//!
//! ```
//! use cpmesh_pipeline::Registry;
//! let mut registry = Registry::new();
//! cpmesh_plugin_sheets::register(&mut registry);
//! let text = registry.describe();
//! assert!(text.contains("fab.panels") && text.contains("fab.sheets"));
//! assert!(text.contains("sheet_width"));
//! ```

use std::sync::Arc;
use std::time::Instant;

pub mod sanity;

use cpmesh_cp::CpMesh;
use cpmesh_export::{DxfSheetWriter, Paper, PdfOptions, PdfWriter, TitleBlock};
use cpmesh_fab::{
    CsvTable, DrawOptions, FabError, FigureRole, FlatPart, Layout, LayoutStats, NestOptions,
    NestProgress, PanelOptions, PartSet, Report, ReportFigure, Rotation, SheetSpec, StockSheet,
    draw_sheets_with, nest_stock_with, panels_csv, panels_dxf3d, panels_from_cp, panels_obj,
    sheet_name,
};
use cpmesh_pipeline::units::{Length, Units};
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, Recipient, Registry, SlotSpec, Stage, StageContext,
    StageError, StageOptions, toml,
};

pub mod bom;
pub mod types;

/// Registers `fab.panels`, `fab.sheets` and `fab.bom`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(Panels));
    r.add(Box::new(Sheets));
    r.add(Box::new(bom::Bom));
}

/// The `sheets` output of `fab.sheets`: the layout and the parts in layout order,
/// with the sheets' material.
#[derive(Debug, Clone)]
pub struct CutSheets {
    pub layout: Layout,
    pub parts: Vec<FlatPart>,
    pub stats: LayoutStats,
    /// The id of the `fab.sheets` stage that made them (names the sheet set).
    pub set: String,
    /// The folder of its files (the stage's `dir`, empty for the output folder).
    pub folder: String,
    pub material: SheetMaterial,
}

/// What the sheets of one `fab.sheets` stage are made of (its options
/// `material`, `thickness`, `density`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SheetMaterial {
    pub name: Option<String>,
    /// Model units.
    pub thickness: Option<f64>,
    /// kg/m³.
    pub density_kg_m3: Option<f64>,
}

/// A density as written: `"7850 kg/m3"`, `"2.7 g/cm3"`, `"7.85 t/m3"` (also `m^3`,
/// `m³`, `cm^3`, `cm³`), in kg/m³.
pub fn parse_density(text: &str) -> Result<f64, String> {
    let expected = || {
        format!(
            "density `{text}`: expected a number and a unit, kg/m3, g/cm3 or t/m3, e.g. \"7850 kg/m3\""
        )
    };
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-')))
        .ok_or_else(expected)?;
    let (num, unit) = t.split_at(split);
    let v: f64 = num.trim().parse().map_err(|_| expected())?;
    let unit: String = unit
        .trim()
        .replace("^3", "3")
        .replace('\u{b3}', "3")
        .to_ascii_lowercase();
    let factor = match unit.as_str() {
        "kg/m3" => 1.0,
        "g/cm3" | "t/m3" => 1000.0,
        _ => return Err(expected()),
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("density `{text}` must be > 0"));
    }
    Ok(v * factor)
}

/// `fab.panels`: flat panels of a CP mesh.
#[derive(Debug)]
pub struct Panels;

#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct PanelOpts {
    /// Inward offset of every panel outline (model units); the engraved incircle shrinks with it
    #[option(default = 0.0, min = 0.0)]
    gap: f64,
    /// Part id prefix: P gives P001 … P600 for 600 faces
    #[option(default = "P")]
    id_prefix: String,
}

impl Stage for Panels {
    fn name(&self) -> &'static str {
        "fab.panels"
    }
    fn summary(&self) -> &'static str {
        "Flat triangular panels of the CP mesh: exact flattening, incircle engraved, node-axis drill mark, part ids"
    }
    fn options(&self) -> &'static [OptionSpec] {
        PanelOpts::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::CpMesh,
            "the CP mesh (cpmesh_cp::CpMesh)",
        )];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "panels",
            ArtifactKind::Parts,
            "one flat panel per triangle (cpmesh_fab::PartSet)",
        )];
        S
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec!["panels.csv", "panels.obj", "panels_3d.dxf"]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: PanelOpts = ctx.options()?;
        let cp: Arc<CpMesh> = ctx.input("mesh")?;
        cpmesh_cp::report_input_exactness(ctx, &cp, "the engraved incircles and node-axis marks");
        let set = panels_from_cp(
            &cp,
            &PanelOptions {
                gap: o.gap,
                id_prefix: o.id_prefix,
            },
        )
        .map_err(StageError::other)?;
        let obj = panels_obj(&cp, &set).map_err(StageError::other)?;
        ctx.write_bytes("panels.obj", obj.as_bytes())?;
        let csv = panels_csv(&cp, &set, ctx.units()).map_err(StageError::other)?;
        let dxf =
            panels_dxf3d(&cp, &set, ctx.unit(), ctx.export_unit()).map_err(StageError::other)?;
        ctx.write_documented(
            "panels.csv",
            cpmesh_fab::panels_table(ctx.units()).markdown(),
            |w| w.write_all(&csv),
        )?;
        ctx.write_bytes("panels_3d.dxf", &dxf)?;
        ctx.deliver(Recipient::Workshop, "panels.csv");
        ctx.deliver(Recipient::Architect, "panels_3d.dxf");
        let max_err = set
            .parts
            .iter()
            .map(|p| p.flatness_error)
            .fold(0.0, f64::max);
        ctx.metric("parts", set.parts.len());
        ctx.metric("max_flattening_error", max_err);
        ctx.metric("area", set.area());
        ctx.output("panels", set)
    }
}

/// `fab.sheets`: nest parts on sheets, write DXF per sheet, the PDF and `parts.csv`.
#[derive(Debug)]
pub struct Sheets;

/// The options of `fab.sheets`. Lengths (`ty = "length"`) take `"3000 mm"` or a bare
/// number in model units and arrive here converted to model units.
#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct SheetOpts {
    /// Sheet width (a length: "3000 mm", or a bare number in model units), used when `stock` is empty
    #[option(ty = "length", default = "3000 mm", min = 0.0)]
    sheet_width: f64,
    /// Sheet height (a length), used when `stock` is empty
    #[option(ty = "length", default = "1500 mm", min = 0.0)]
    sheet_height: f64,
    /// Stock list of sheet sizes with quantities, each with its unit: "3000 x 1500 mm * 10" (10 sheets), "2500 x 1250 mm" (as many as needed); mixed sizes are chosen per sheet. Empty: unlimited sheet_width x sheet_height
    #[option(default = [])]
    stock: Vec<String>,
    /// Free border on every sheet side (a length)
    #[option(ty = "length", default = "10 mm", min = 0.0)]
    margin: f64,
    /// Minimum distance between parts (kerf plus tolerance, a length)
    #[option(ty = "length", default = "3 mm", min = 0.0)]
    spacing: f64,
    /// Parts may be turned in the plane (never mirrored)
    #[option(default = true)]
    allow_rotation: bool,
    /// With allow_rotation: "any" angle, or "half_turns" (0° and 180° only, e.g. to keep a grain or print direction along the sheet)
    #[option(default = "any", values = ["any", "half_turns"])]
    turns: String,
    /// Largest part-label height (a length); labels shrink to fit their part
    #[option(ty = "length", default = "25 mm", min = 0.0)]
    label_height: f64,
    /// Drill mark radius (a length; default: 5 % of each part's inradius)
    #[option(ty = "length", min = 0.0)]
    drill_radius: Option<f64>,
    /// PDF paper, landscape
    #[option(default = "a3", values = ["a3", "a4"])]
    paper: String,
    /// Material of these sheets, for the title blocks, the cover and bom.csv (e.g. "aluminium 5754 H22")
    material: Option<String>,
    /// Sheet thickness (a length), for the title blocks and the masses in bom.csv
    #[option(ty = "length", min = 0.0)]
    thickness: Option<f64>,
    /// Density of the material with its unit: "2700 kg/m3", "2.7 g/cm3"; with `thickness` it gives the masses in bom.csv
    density: Option<String>,
    /// Seconds the nester may spend improving its first layout (an upper bound: the work is counted, so the same input, seed and time limit give the same sheets); 0: no improvement
    #[option(default = 5.0, min = 0.0)]
    time_limit: f64,
    /// Seed of the nester's improvement (another seed gives another layout, never more sheets than the first one)
    #[option(default = 1, min = 0)]
    seed: u64,
}

/// One stock-list entry as written: `"<width> x <height> <unit> [* <count>]"`; each
/// length may carry its own unit, a bare width takes the height's unit
/// (`"3000 x 1500 mm"`); a pair without any unit is an error that shows the fix.
fn parse_stock_entry(text: &str, model: Units) -> Result<StockSheet, String> {
    let expected = || {
        format!(
            "stock entry `{text}`: expected \"<width> x <height> [unit] [* <count>]\", e.g. \"3000 x 1500 mm * 10\""
        )
    };
    let (size, count) = match text.split_once('*') {
        Some((a, c)) => {
            let n: usize = c.trim().parse().map_err(|_| expected())?;
            if n == 0 {
                return Err(format!(
                    "stock entry `{text}`: the count must be at least 1"
                ));
            }
            (a, Some(n))
        }
        None => (text, None),
    };
    let (w, h) = size.split_once(['x', 'X', '×']).ok_or_else(expected)?;
    let w: Length = w
        .parse()
        .map_err(|e| format!("stock entry `{text}`: {e}"))?;
    let h: Length = h
        .parse()
        .map_err(|e| format!("stock entry `{text}`: {e}"))?;
    // A stock size is bought in a trade format, never in model units: a bare
    // "4000x2000" in a metre project would be a sheet of 4 km.
    let Some(unit) = h.unit.or(w.unit) else {
        return Err(format!(
            "stock entry `{text}` has no unit; write it with one, e.g. \"{} x {} mm{}\"",
            w.value,
            h.value,
            count.map_or(String::new(), |n| format!(" * {n}"))
        ));
    };
    let w = Length {
        unit: w.unit.or(Some(unit)),
        ..w
    };
    let (width, height) = (w.in_units(model), h.in_units(model));
    if width <= 0.0 || height <= 0.0 {
        return Err(format!(
            "stock entry `{text}`: width and height must be > 0"
        ));
    }
    Ok(StockSheet {
        width,
        height,
        count,
    })
}

impl Stage for Sheets {
    fn name(&self) -> &'static str {
        "fab.sheets"
    }
    fn summary(&self) -> &'static str {
        "Nest parts on sheets; DXF per sheet, PDF cut sheets with report pages, parts.csv"
    }
    fn options(&self) -> &'static [OptionSpec] {
        SheetOpts::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required(
                "parts",
                ArtifactKind::Parts,
                "part sets to nest together, e.g. [\"panels\", \"beams.plates\"] (cpmesh_fab::PartSet each)",
            )
            .many(),
            SlotSpec::optional(
                "reports",
                ArtifactKind::Tables,
                "reports printed as PDF pages, in this order (cpmesh_fab::Report each)",
            )
            .many(),
            SlotSpec::optional(
                "more_parts",
                ArtifactKind::Parts,
                "one more part set (older form of a second `parts` entry)",
            ),
            SlotSpec::optional(
                "report_1",
                ArtifactKind::Tables,
                "one more report (older form of a `reports` entry)",
            ),
            SlotSpec::optional(
                "report_2",
                ArtifactKind::Tables,
                "one more report (older form of a `reports` entry)",
            ),
            SlotSpec::optional(
                "report_3",
                ArtifactKind::Tables,
                "one more report (older form of a `reports` entry)",
            ),
            SlotSpec::optional(
                "report_4",
                ArtifactKind::Tables,
                "report for the PDF, e.g. the key plan (cpmesh_fab::Report)",
            ),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "sheets",
            ArtifactKind::Sheets,
            "the layout (cpmesh_plugin_sheets::CutSheets)",
        )];
        S
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec!["cut_sheets.pdf", "parts.csv", "sheets/"]
    }
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let f = |k: &str| {
            options
                .get(k)
                .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
        };
        let mut issues = Vec::new();
        // A cut has a width and a sheet edge a clamp: zero is never meant (the option
        // lists' `min` is inclusive, so "> 0" is checked here).
        for (name, what) in [
            ("spacing", "the kerf plus a tolerance between parts"),
            ("margin", "the free border on every sheet side"),
        ] {
            let value = match options.get(name) {
                Some(toml::Value::String(t)) => t.parse::<Length>().ok().map(|l| l.value),
                Some(v) => v.as_float().or(v.as_integer().map(|i| i as f64)),
                None => None,
            };
            if let Some(v) = value.filter(|&v| v <= 0.0) {
                issues.push(OptionIssue::new(
                    name,
                    format!("`{name}` ({what}) must be > 0, got {v}; e.g. \"3 mm\""),
                ));
            }
        }
        let stock: Vec<&str> = options
            .get("stock")
            .and_then(|v| v.as_array())
            .map(|a| a.iter().filter_map(|x| x.as_str()).collect())
            .unwrap_or_default();
        // Syntax and units only: a bare number's size depends on the project units,
        // which the run converts with.
        let mut sizes = Vec::new();
        for e in &stock {
            match parse_stock_entry(e, Units::Millimetres) {
                Ok(s) => sizes.push((s.width, s.height)),
                Err(m) => issues.push(OptionIssue::new("stock", m)),
            }
        }
        if let Some(d) = options.get("density").and_then(|v| v.as_str())
            && let Err(m) = parse_density(d)
        {
            issues.push(OptionIssue::new("density", m));
        }
        if let (Some(w), Some(h), Some(m)) = (f("sheet_width"), f("sheet_height"), f("margin"))
            && stock.is_empty()
            && 2.0 * m >= w.min(h)
        {
            issues.push(OptionIssue::new(
                "margin",
                format!("margin {m} leaves no usable area on a {w} x {h} sheet"),
            ));
        }
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: SheetOpts = ctx.options()?;
        let start = Instant::now();
        let mut sets: Vec<Arc<PartSet>> = Vec::new();
        let more = ctx.input_opt::<PartSet>("more_parts")?;
        for s in ctx.inputs::<PartSet>("parts")?.into_iter().chain(more) {
            if !sets.iter().any(|x| Arc::ptr_eq(x, &s)) {
                sets.push(s);
            }
        }
        let mut reports: Vec<Arc<Report>> = Vec::new();
        // Per report: the PDF of the earlier `fab.sheets` stage given it too, which
        // printed its key plan (the key plan is printed once per job).
        let mut printed_in: Vec<Option<String>> = Vec::new();
        let mut listed: Vec<(Arc<Report>, Option<String>)> = Vec::new();
        for slot in ["reports", "report_1", "report_2", "report_3", "report_4"] {
            let arts = if slot == "reports" {
                ctx.inputs::<Report>(slot)?
            } else {
                ctx.input_opt::<Report>(slot)?.into_iter().collect()
            };
            let earlier = ctx.earlier_stages_given(slot);
            for (r, before) in arts.into_iter().zip(earlier) {
                let first =
                    before
                        .iter()
                        .find(|s| s.name() == self.name())
                        .map(|s| match s.dir() {
                            Some(d) => format!("{d}/cut_sheets.pdf (sheet set `{}`)", s.id()),
                            None => format!("cut_sheets.pdf (sheet set `{}`)", s.id()),
                        });
                listed.push((r, first));
            }
        }
        for (r, first) in listed {
            if !reports.iter().any(|x| Arc::ptr_eq(x, &r)) {
                reports.push(r);
                printed_in.push(first);
            }
        }
        let parts: Vec<FlatPart> = sets.iter().flat_map(|s| s.parts.iter().cloned()).collect();
        let mut seen = std::collections::HashSet::new();
        for p in &parts {
            if !seen.insert(p.id.as_str()) {
                return Err(StageError::msg(format!(
                    "part id {} occurs twice; part ids must be unique across all inputs",
                    p.id
                )));
            }
        }
        let spec = SheetSpec {
            width: o.sheet_width,
            height: o.sheet_height,
            margin: o.margin,
            spacing: o.spacing,
            rotation: match (o.allow_rotation, o.turns.as_str()) {
                (false, _) => Rotation::Off,
                (true, "half_turns") => Rotation::HalfTurns,
                (true, _) => Rotation::Any,
            },
        };
        let stock_at = ctx.option_location("stock");
        let stock: Vec<StockSheet> = o
            .stock
            .iter()
            .map(|e| parse_stock_entry(e, ctx.unit()))
            .collect::<Result<_, _>>()
            .map_err(|m| StageError::msg(format!("{stock_at}: {m}")))?;
        let units = ctx.unit();
        let draw_units = ctx.export_unit();
        let scale = units.factor_to(draw_units);
        let du = draw_units.abbrev();
        let len = |v: f64| format!("{} {du}", cpmesh_export::format_number(v * scale, 3));
        // Before the nesting, so a run with a part too large stops at once, naming it.
        sanity::check_parts_fit(&parts, &spec, &stock, &len).map_err(|m| {
            let at = if stock.is_empty() {
                ctx.option_location("sheet_width")
            } else {
                stock_at.clone()
            };
            StageError::msg(format!("{at}: {m}"))
        })?;
        let t_nest = Instant::now();
        let nest_options = NestOptions {
            time_limit: o.time_limit,
            seed: o.seed,
            evaluations: None,
        };
        let total = parts.len() as u64;
        let mut placed_sheets = 0;
        let nested = nest_stock_with(&parts, &spec, &stock, &nest_options, &mut |p| match p {
            NestProgress::Placed {
                placed,
                total,
                sheets,
            } => {
                placed_sheets = sheets;
                ctx.progress(
                    placed as u64,
                    total as u64,
                    &format!("parts placed on {sheets} sheets"),
                );
            }
            NestProgress::Phase("improve") => ctx.progress(
                total,
                total,
                &format!(
                    "parts placed on {placed_sheets} sheets; improving for up to {} s",
                    o.time_limit
                ),
            ),
            NestProgress::Improved { sheets, .. } => {
                ctx.progress(total, total, &format!("improved: {sheets} sheets"));
            }
            NestProgress::Phase(_) => {}
        });
        let layout = nested.map_err(|e| match e {
            // Where the sheet sizes were written: the stock list, or the sheet size.
            FabError::PartTooLarge { .. } | FabError::StockExhausted { .. } => {
                let at = if stock.is_empty() {
                    ctx.option_location("sheet_width")
                } else {
                    stock_at.clone()
                };
                StageError::msg(format!("{at}: {e}"))
            }
            e => StageError::other(e),
        })?;
        let nest_seconds = t_nest.elapsed().as_secs_f64();
        let stats = layout.stats(&parts);
        let sheet_use = layout.sheet_use(&parts);
        let own_warnings =
            sanity::sanity_warnings(&layout, &parts, &stats, units.mm_per_unit(), &len);
        for w in &own_warnings {
            ctx.warn(w.clone());
        }
        let draw = DrawOptions {
            label_height: o.label_height,
            drill_radius: o.drill_radius,
            scale,
            sheet_prefix: String::new(),
        };
        let sheet_names: Vec<String> = (0..layout.sheets)
            .map(|s| sheet_name("", s, layout.sheets))
            .collect();
        let mut dxf = DxfSheetWriter::new(draw_units);
        draw_sheets_with(&layout, &parts, &mut dxf, &draw);
        for (name, bytes) in dxf.sheet_files().map_err(StageError::other)? {
            ctx.write_bytes(&format!("sheets/sheet_{name}.dxf"), &bytes)?;
        }

        let paper = match o.paper.as_str() {
            "a4" => Paper::A4Landscape,
            _ => Paper::A3Landscape,
        };
        let density = o
            .density
            .as_deref()
            .map(parse_density)
            .transpose()
            .map_err(|m| StageError::msg(format!("{}: {m}", ctx.option_location("density"))))?;
        let material = SheetMaterial {
            name: o.material.clone(),
            thickness: o.thickness,
            density_kg_m3: density,
        };
        let pct = |v: f64| format!("{:.1} %", 100.0 * v);
        let um = units.abbrev();
        let title_block = TitleBlock {
            material: material.name.clone(),
            thickness: material.thickness.map(len),
            date: ctx.issue_date(),
            revision: ctx.revision().map(str::to_owned),
        };
        let mut pdf = PdfWriter::new(PdfOptions {
            project: ctx.project_name().to_owned(),
            units: draw_units,
            paper,
            title_block: title_block.clone(),
        });
        draw_sheets_with(&layout, &parts, &mut pdf, &draw);
        let to_buy = sheets_to_buy(&sheet_use, len);
        let cutting: Vec<f64> = per_sheet_cutting_length(&layout, &parts);
        let cutting_total: f64 = cutting.iter().sum();
        let mass = material.mass_kg(stats.part_area, units);
        let bought_mass = material.mass_kg(stats.bought_area, units);
        let kg = |m: Option<f64>| {
            m.map_or_else(
                || "- (needs thickness and density)".to_string(),
                |m| format!("{m:.1} kg"),
            )
        };

        // Front matter in reading order: cover, summary, sheet list, key plan.
        let key_plan: Vec<&ReportFigure> = reports
            .iter()
            .zip(&printed_in)
            .filter(|(_, before)| before.is_none())
            .flat_map(|(r, _)| r.figures.iter())
            .filter(|f| f.role == FigureRole::KeyPlan)
            .collect();
        let mut key_plan_elsewhere: Vec<&str> = Vec::new();
        for (r, before) in reports.iter().zip(&printed_in) {
            if let Some(at) = before
                && r.figures.iter().any(|f| f.role == FigureRole::KeyPlan)
                && !key_plan_elsewhere.contains(&at.as_str())
            {
                key_plan_elsewhere.push(at);
            }
        }
        let key_plan_at = if !key_plan.is_empty() {
            format!(
                "in this PDF, the {} pages after the sheet list",
                key_plan.len()
            )
        } else if !key_plan_elsewhere.is_empty() {
            format!("in {}", key_plan_elsewhere.join(", "))
        } else {
            "- (no report.key_plan among the reports)".to_owned()
        };
        let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".into());
        let cover: Vec<Vec<String>> = [
            ("job", ctx.project_name().to_owned()),
            ("sheet set", ctx.id().to_string()),
            (
                "date",
                title_block
                    .date
                    .clone()
                    .unwrap_or_else(|| "not dated".into()),
            ),
            ("revision", or_dash(title_block.revision.clone())),
            ("model units", um.to_owned()),
            ("drawing units", du.to_owned()),
            ("material", or_dash(material.name.clone())),
            ("thickness", or_dash(title_block.thickness.clone())),
            (
                "density",
                or_dash(material.density_kg_m3.map(|d| format!("{d} kg/m3"))),
            ),
            ("sheets to buy", to_buy.clone()),
            ("parts", parts_by_kind(&parts)),
            ("key plan", key_plan_at.clone()),
            (
                "cutting length",
                format!("{} {um}", cpmesh_export::format_number(cutting_total, 3)),
            ),
            ("mass of the parts", kg(mass)),
            ("mass of the sheets bought", kg(bought_mass)),
            (
                "material use",
                format!(
                    "{} of the bought sheet area",
                    pct(stats.bought_material_use)
                ),
            ),
        ]
        .into_iter()
        .map(|(k, v)| vec![k.to_owned(), v])
        .collect();
        pdf.add_front_table_page(
            &format!("{}: cut sheets ({})", ctx.project_name(), ctx.id()),
            &["", ""],
            &cover,
        );
        let mut lines = vec![
            format!(
                "Project: {} (model units: {um}; drawings in {du})",
                ctx.project_name()
            ),
            format!(
                "Sheets: {} (area lower bound {}), margin {}, spacing {}, rotation {}",
                stats.sheets,
                stats.sheets_lower_bound,
                len(spec.margin),
                len(spec.spacing),
                match spec.rotation {
                    Rotation::Any => "allowed",
                    Rotation::HalfTurns => "half turns only",
                    Rotation::Off => "not allowed",
                }
            ),
            format!("Parts: {} (area {:.4} {um}2)", stats.parts, stats.part_area),
            format!(
                "Material use: {} of the bought sheet area, {} inside the margins; {} of the used area",
                pct(stats.bought_material_use),
                pct(stats.material_use),
                pct(stats.used_area_material_use)
            ),
        ];
        lines.push(format!("Sheets to buy: {to_buy}"));
        lines.push(format!("Key plan: {key_plan_at}"));
        // The run's warnings so far (a solve let through inexact, parts grown) and this
        // stage's: the PDF is what reaches the workshop.
        let mut warnings: Vec<(String, String)> = ctx
            .earlier_warnings()
            .into_iter()
            .map(|(id, w)| (id.to_string(), w))
            .collect();
        warnings.extend(
            own_warnings
                .iter()
                .map(|w| (ctx.id().to_string(), w.clone())),
        );
        lines.extend(sanity::summary_warning_lines(&warnings));
        for r in &reports {
            lines.extend(r.lines.iter().cloned());
        }
        pdf.add_front_text_page("Summary", &lines);
        let sheet_rows: Vec<Vec<String>> = sheet_names
            .iter()
            .zip(&sheet_use)
            .zip(&cutting)
            .enumerate()
            .map(|(i, ((name, u), c))| {
                vec![
                    format!("{name} ({} of {})", i + 1, sheet_names.len()),
                    format!(
                        "{} x {}",
                        cpmesh_export::format_number(u.width * scale, 3),
                        len(u.height)
                    ),
                    u.parts.to_string(),
                    format!("{} {um}", cpmesh_export::format_number(*c, 3)),
                    pct(u.use_fraction),
                ]
            })
            .collect();
        pdf.add_front_table_page(
            "Sheets",
            &["sheet", "stock", "parts", "cutting length", "use"],
            &sheet_rows,
        );
        for f in &key_plan {
            pdf.add_front_figure_page(&f.title, &f.drawing);
        }
        if key_plan.is_empty() && !key_plan_elsewhere.is_empty() {
            pdf.add_front_text_page(
                "Key plan",
                &[
                    format!(
                        "The key plan, with every part id at its place, is printed once per job: {key_plan_at}."
                    ),
                    "The part ids on these sheets are the ids on it.".to_owned(),
                ],
            );
        }
        // After the sheets, for reference: each report's charts, then its tables.
        for r in &reports {
            for f in r.figures.iter().filter(|f| f.role == FigureRole::Chart) {
                pdf.add_figure_page(&f.title, &f.drawing);
            }
            for t in &r.tables {
                let header: Vec<&str> = t.header.iter().map(String::as_str).collect();
                pdf.add_table_page(&t.title, &header, &t.rows);
            }
        }
        let pdf_bytes = pdf.to_bytes().map_err(StageError::other)?;
        ctx.write_bytes("cut_sheets.pdf", &pdf_bytes)?;

        let placements = layout.placements.clone();
        let ids: Vec<(String, String)> = parts
            .iter()
            .map(|p| (p.id.clone(), p.kind.clone()))
            .collect();
        let use_of: Vec<f64> = sheet_use.iter().map(|u| u.use_fraction).collect();
        let table = parts_table(um);
        ctx.write_documented("parts.csv", table.markdown(), |w| {
            let mut t = table.writer(w)?;
            for ((id, kind), pl) in ids.iter().zip(&placements) {
                t.row([
                    id.clone(),
                    kind.clone(),
                    (pl.sheet + 1).to_string(),
                    pl.x.to_string(),
                    pl.y.to_string(),
                    pl.rotation_deg().to_string(),
                    format!("{:.4}", use_of[pl.sheet]),
                ])?;
            }
            t.finish()
        })?;

        for f in ["cut_sheets.pdf", "sheets/", "parts.csv"] {
            ctx.deliver(Recipient::Workshop, f);
        }
        ctx.metric("sheets", stats.sheets);
        ctx.metric("sheets_to_buy", &to_buy);
        ctx.metric("sheets_lower_bound", stats.sheets_lower_bound);
        ctx.metric("sheets_kerf_bound", stats.sheets_kerf_bound);
        // The previous row packer's count (one unlimited sheet size only): never fewer.
        ctx.metric("row_packer_sheets", layout.row_packer_sheets);
        ctx.metric(
            "sheets_vs_lower_bound",
            format!(
                "{} sheets, area lower bound {} (part area / usable sheet area)",
                stats.sheets, stats.sheets_lower_bound
            ),
        );
        ctx.metric("parts", stats.parts);
        ctx.metric("bought_material_use", stats.bought_material_use);
        ctx.metric("material_use", stats.material_use);
        ctx.metric("used_area_material_use", stats.used_area_material_use);
        ctx.metric("part_area", stats.part_area);
        ctx.metric("usable_sheet_area", stats.usable_sheet_area);
        ctx.metric("bought_area", stats.bought_area);
        // Per sheet in sheet order: size, parts, part area, use of the whole sheet.
        ctx.metric("sheet_use", &sheet_use);
        ctx.metric("export_units", draw_units.name());
        ctx.metric("cutting_length", cutting_total);
        if let Some(m) = mass {
            ctx.metric("part_mass_kg", m);
        }
        ctx.metric("rows", format!("{:?}", layout.rows));
        ctx.metric("reports", reports.len());
        ctx.metric(
            "seconds",
            serde_json_like(nest_seconds, start.elapsed().as_secs_f64()),
        );
        let folder = ctx.dir().unwrap_or_default().to_owned();
        ctx.output(
            "sheets",
            CutSheets {
                layout,
                parts,
                stats,
                set: ctx.id().to_string(),
                folder,
                material,
            },
        )
    }
}

/// The definition of `parts.csv` (model units `um`).
fn parts_table(um: &str) -> CsvTable {
    CsvTable::new("parts.csv", "one row per part on the cut sheets of this folder")
        .note(format!("Sheet point = R(rotation) part point + (x, y), in model units ({um}); the part point is in the part's own flat outline as drawn, and the sheet's lower left corner is (0, 0)."))
        .col("id", "part id, as on the sheet label and in the part tables")
        .col("kind", "part family: panel, plate, ...")
        .col("sheet", "number of the sheet (1-based), as in sheets/sheet_<n>.dxf and the PDF")
        .col(format!("x_{um}"), "translation of the part on its sheet, x")
        .col(format!("y_{um}"), "translation of the part on its sheet, y")
        .col("rotation_deg", "rotation of the part on its sheet, counter-clockwise (never mirrored)")
        .col("sheet_use", "part area of that sheet over its whole area (0..1)")
}

/// The cutting length of every sheet (sum of [`FlatPart::cutting_length`] of its parts).
fn per_sheet_cutting_length(layout: &Layout, parts: &[FlatPart]) -> Vec<f64> {
    let mut c = vec![0.0; layout.sheets];
    for (p, pl) in parts.iter().zip(&layout.placements) {
        c[pl.sheet] += p.cutting_length();
    }
    c
}

/// "612 (600 panel, 12 plate)": the part count by kind in order of first appearance.
fn parts_by_kind(parts: &[FlatPart]) -> String {
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for p in parts {
        match kinds.iter_mut().find(|(k, _)| *k == p.kind) {
            Some((_, n)) => *n += 1,
            None => kinds.push((&p.kind, 1)),
        }
    }
    let by: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    format!("{} ({})", parts.len(), by.join(", "))
}

impl SheetMaterial {
    /// The mass of `area` (model units²) of this material, when thickness and
    /// density are known.
    pub fn mass_kg(&self, area: f64, model: Units) -> Option<f64> {
        let m = model.factor_to(Units::Metres);
        Some(area * m * m * self.thickness? * m * self.density_kg_m3?)
    }
}

/// The sheets a run needs, per size in order of first use: "31 × 3000 x 1500 mm,
/// 1 × 2000 x 1000 mm" (`len` formats a length with its drawing unit).
fn sheets_to_buy(sheet_use: &[cpmesh_fab::SheetUse], len: impl Fn(f64) -> String) -> String {
    let mut sizes: Vec<([f64; 2], usize)> = Vec::new();
    for u in sheet_use {
        match sizes.iter_mut().find(|(s, _)| *s == [u.width, u.height]) {
            Some((_, n)) => *n += 1,
            None => sizes.push(([u.width, u.height], 1)),
        }
    }
    sizes
        .iter()
        .map(|&([w, h], n)| {
            // The unit once, after the height: "3000 x 1500 mm".
            let w = len(w);
            let w = w.split(' ').next().unwrap_or(&w).to_owned();
            format!("{n} × {w} x {}", len(h))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `{ "nest": s, "total": s }` without pulling serde_json into the library.
fn serde_json_like(nest: f64, total: f64) -> std::collections::BTreeMap<&'static str, f64> {
    [("nest", nest), ("total", total)].into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_pipeline::OptionType;

    #[test]
    fn densities_convert_to_kg_per_m3_and_bad_ones_say_what_is_expected() {
        assert_eq!(parse_density("7850 kg/m3").unwrap(), 7850.0);
        assert_eq!(parse_density("2700kg/m^3").unwrap(), 2700.0);
        assert_eq!(parse_density("2.7 g/cm3").unwrap(), 2700.0);
        assert_eq!(parse_density("7.85 t/m\u{b3}").unwrap(), 7850.0);
        for bad in ["7850", "7850 kg", "heavy", "-1 kg/m3", "0 g/cm3"] {
            let e = parse_density(bad).unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn mass_is_area_times_thickness_times_density_in_metres() {
        // 2 m² of 3 mm aluminium at 2700 kg/m³ is 16.2 kg, in mm and in m models.
        let mm = SheetMaterial {
            name: None,
            thickness: Some(3.0),
            density_kg_m3: Some(2700.0),
        };
        let got = mm.mass_kg(2.0e6, Units::Millimetres).unwrap();
        assert!((got - 16.2).abs() < 1e-9, "{got}");
        let m = SheetMaterial {
            thickness: Some(0.003),
            ..mm.clone()
        };
        assert!((m.mass_kg(2.0, Units::Metres).unwrap() - 16.2).abs() < 1e-9);
        let no_density = SheetMaterial {
            density_kg_m3: None,
            ..mm
        };
        assert_eq!(no_density.mass_kg(2.0e6, Units::Millimetres), None);
    }

    #[test]
    fn sheets_to_buy_counts_each_size_in_order_of_first_use() {
        let sheet = |width, height| cpmesh_fab::SheetUse {
            width,
            height,
            parts: 1,
            part_area: 0.1,
            use_fraction: 0.1,
        };
        let used = [
            sheet(3.0, 1.5),
            sheet(3.0, 1.5),
            sheet(2.0, 1.0),
            sheet(3.0, 1.5),
        ];
        let mm = |v: f64| format!("{} mm", 1000.0 * v);
        assert_eq!(
            sheets_to_buy(&used, mm),
            "3 × 3000 x 1500 mm, 1 × 2000 x 1000 mm"
        );
    }

    // The option lists as they were written by hand before the `StageOptions` derive.
    const HAND_WRITTEN_PANELS: &[OptionSpec] = &[
        OptionSpec::float(
            "gap",
            "Inward offset of every panel outline (model units); the engraved incircle shrinks with it",
        )
        .default("0.0")
        .min(0.0),
        OptionSpec::string("id_prefix", "Part id prefix: P gives P001 … P600 for 600 faces")
            .default("\"P\""),
    ];
    const HAND_WRITTEN_SHEETS: &[OptionSpec] = &[
        OptionSpec::length(
            "sheet_width",
            "Sheet width (a length: \"3000 mm\", or a bare number in model units), used when `stock` is empty",
        )
        .default("\"3000 mm\"")
        .min(0.0),
        OptionSpec::length("sheet_height", "Sheet height (a length), used when `stock` is empty")
            .default("\"1500 mm\"")
            .min(0.0),
        OptionSpec::new(
            "stock",
            OptionType::StringArray,
            "Stock list of sheet sizes with quantities: \"3000 x 1500 mm * 10\" (10 sheets), \"2500 x 1250 mm\" (as many as needed); mixed sizes are chosen per sheet. Empty: unlimited sheet_width x sheet_height",
        )
        .default("[]"),
        OptionSpec::length("margin", "Free border on every sheet side (a length)")
            .default("\"10 mm\"")
            .min(0.0),
        OptionSpec::length(
            "spacing",
            "Minimum distance between parts (kerf plus tolerance, a length)",
        )
        .default("\"3 mm\"")
        .min(0.0),
        OptionSpec::bool(
            "allow_rotation",
            "Parts may be turned in the plane (never mirrored)",
        )
        .default("true"),
        OptionSpec::one_of(
            "turns",
            &["any", "half_turns"],
            "With allow_rotation: \"any\" angle, or \"half_turns\" (0° and 180° only, e.g. to keep a grain or print direction along the sheet)",
        )
        .default("\"any\""),
        OptionSpec::length(
            "label_height",
            "Largest part-label height (a length); labels shrink to fit their part",
        )
        .default("\"25 mm\"")
        .min(0.0),
        OptionSpec::length(
            "drill_radius",
            "Drill mark radius (a length; default: 5 % of each part's inradius)",
        )
        .optional()
        .min(0.0),
        OptionSpec::one_of("paper", &["a3", "a4"], "PDF paper, landscape").default("\"a3\""),
        OptionSpec::string("material", "").optional(),
        OptionSpec::length("thickness", "").optional().min(0.0),
        OptionSpec::string("density", "").optional(),
        OptionSpec::float("time_limit", "Seconds the nester may spend improving")
            .default("5.0")
            .min(0.0),
        OptionSpec::int("seed", "Seed of the nester's improvement")
            .default("1")
            .min(0.0),
    ];
    /// The derive reproduces the hand-written option list exactly (names, types,
    /// defaults, bounds, input files, docs), so configs and STAGES.md are unchanged;
    /// the defaults and every enum value deserialize into the options struct.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(PanelOpts::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_PANELS)
        );
        cpmesh_pipeline::check_stage_options::<PanelOpts>().unwrap();
        assert_eq!(
            cpmesh_pipeline::without_docs(SheetOpts::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_SHEETS)
        );
        cpmesh_pipeline::check_stage_options::<SheetOpts>().unwrap();
    }
}
