//! `fab.bom`: the bill of materials of a job, from every sheet set (`fab.sheets`
//! outputs) and, when wired, the hex-dual beams and their node catalogue.
//!
//! * `bom.csv`: one row per part family of each sheet set (count, cutting length,
//!   area, mass) followed by one row per part type of that family (parts that are
//!   one shape within `type_tolerance`, see [`crate::types`]), per stock size of each sheet set (sheets to buy, their area and
//!   mass), for the beams (count, total length), per node type (count), and the
//!   totals;
//! * `bom_sheets.csv`: one row per sheet: its parts, cutting length and material use;
//! * `bom.pdf`: the same two tables as pages, after a cover with job, date and
//!   revision; the part types of one part each are folded into one row per family.
//!
//! Masses come from each sheet set's `thickness` and `density` options (see
//! [`crate::SheetMaterial`]); a set without them has empty mass cells.

use std::sync::Arc;

use cpmesh_export::{Paper, PdfOptions, PdfWriter, TitleBlock, format_number};
use cpmesh_fab::{CsvTable, FlatPart};
use cpmesh_pipeline::units::Units;
use cpmesh_pipeline::{
    ArtifactKind, OptionSpec, Recipient, SlotSpec, Stage, StageContext, StageError, StageOptions,
};
use cpmesh_plugin_beams::Beams;

use crate::CutSheets;

/// `fab.bom`: bill of materials over all sheet sets of the job.
#[derive(Debug)]
pub struct Bom;

#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct BomOpts {
    /// PDF paper, landscape
    #[option(default = "a4", values = ["a3", "a4"])]
    paper: String,
    /// Parts of one family are of one type when one, turned in the plane and moved (never mirrored), has every corner, drill mark and engraving within this distance of the other's (a length); bom.csv counts them by type
    #[option(ty = "length", default = "0.5 mm", min = 0.0)]
    type_tolerance: f64,
}

/// The definition of `bom.csv`: lengths and areas in the model unit `u`,
/// thicknesses in the drawing unit `du`.
pub fn bom_table(u: &str, du: &str) -> CsvTable {
    CsvTable::new("bom.csv", "bill of materials of the job: one row per part family, stock size, beam set, node type and total")
        .note("item `part`: the flat parts of one family (the `kind` of parts.csv) on one sheet set; length is their cutting length (outlines and cut-through arcs), area their flat area. item `sheet`: the sheets of one stock size to buy for a sheet set; length is the cutting length on them, area their whole (bought) area. item `beam`: the hex-dual beams, length the sum of their node-to-node lengths (the `length` column of beams.csv). item `node` / `vertex node`: the nodes of one catalogue type (node_catalogue.csv, vertex_node_catalogue.csv). item `total`: the sums over the part rows (family `parts`) and the sheet rows (family `sheets`).")
        .note("item `part type`: the parts of one family of a sheet set that are one shape (see `type`); the type rows of a family add up to its `part` row, and its note names their part ids.")
        .note("Mass = area x thickness x density of the sheet set's options `thickness` and `density`; empty where either is not given (a total then sums the known masses and says so in `note`).")
        .col("item", "part, part type, sheet, beam, node, vertex node or total")
        .col("family", "part kind (panel, plate, ...), stock size, beam kind, node type id, or parts / sheets for the totals")
        .col("type", "part type within the family and sheet set (T1, T2, ... by count, largest first): parts that are one shape, turned in the plane and moved but never mirrored (the sheets are cut and engraved from one face), within the `type_tolerance` of fab.bom at every corner, drill mark and engraving; empty on other rows")
        .col("sheet_set", "id of the fab.sheets stage the row is about (empty for beams and nodes)")
        .col("material", "the sheet set's `material` option (empty: not given)")
        .col(format!("thickness_{du}"), "the sheet set's `thickness` option (empty: not given)")
        .col("count", "number of parts, sheets, beams or nodes")
        .col(format!("length_{u}"), "cutting length (parts, sheets) or total beam length")
        .col(format!("area_{u}2"), "flat part area (parts) or bought sheet area (sheets)")
        .col("mass_kg", "area x thickness x density (empty: thickness or density not given)")
        .col("note", "what the row counts (part type rows: the ids of its parts, ';'-separated)")
}

/// The definition of `bom_sheets.csv`.
pub fn bom_sheets_table(u: &str, du: &str) -> CsvTable {
    CsvTable::new("bom_sheets.csv", "the sheets of the job: one row per sheet of every sheet set")
        .col("sheet_set", "id of the fab.sheets stage")
        .col("folder", "folder of that stage's files (sheets/sheet_<n>.dxf, cut_sheets.pdf); empty: the output folder")
        .col("sheet", "sheet number in its set (1-based), as in parts.csv and the sheet file names")
        .col(format!("width_{du}"), "stock width")
        .col(format!("height_{du}"), "stock height")
        .col("parts", "number of parts on the sheet")
        .col("part_ids", "the ids of those parts, ';'-separated, in layout order")
        .col(format!("cutting_length_{u}"), "cutting length of those parts")
        .col(format!("part_area_{u}2"), "their flat area")
        .col("use", "part area over the whole sheet area (0..1)")
}

fn num(v: f64) -> String {
    v.to_string()
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, num)
}

/// The part families of a set, in order of first appearance: (kind, parts).
fn families(parts: &[FlatPart]) -> Vec<(&str, Vec<&FlatPart>)> {
    let mut out: Vec<(&str, Vec<&FlatPart>)> = Vec::new();
    for p in parts {
        match out.iter_mut().find(|(k, _)| *k == p.kind) {
            Some((_, v)) => v.push(p),
            None => out.push((&p.kind, vec![p])),
        }
    }
    out
}

/// Column of `count` in `bom.csv` (the columns before it are text).
const COUNT: usize = 6;

/// The rows of `bom.csv`; parts of a family are typed within `type_tolerance`
/// (model units).
fn bom_rows(
    sets: &[Arc<CutSheets>],
    beams: Option<&Beams>,
    model: Units,
    draw: Units,
    type_tolerance: f64,
) -> Vec<Vec<String>> {
    let scale = model.factor_to(draw);
    let mut rows = Vec::new();
    let (mut parts_n, mut parts_len, mut parts_area) = (0usize, 0.0, 0.0);
    let (mut sheets_n, mut sheets_len, mut sheets_area) = (0usize, 0.0, 0.0);
    let (mut parts_mass, mut sheets_mass) = (0.0, 0.0);
    let (mut mass_missing, mut mass_known) = (false, false);
    let size = |w: f64, h: f64| {
        format!(
            "{} x {} {}",
            format_number(w * scale, 3),
            format_number(h * scale, 3),
            draw.abbrev()
        )
    };
    let tol_text = format!(
        "{} {}",
        format_number(type_tolerance * scale, 3),
        draw.abbrev()
    );
    // item, family, type, sheet set, material, thickness | count, length, area, mass, note
    let row =
        |text: [&str; 6], count: usize, len: String, area: String, mass: String, note: String| {
            let mut r: Vec<String> = text.iter().map(|t| (*t).to_owned()).collect();
            r.extend([count.to_string(), len, area, mass, note]);
            r
        };
    for s in sets {
        let m = &s.material;
        let material = m.name.clone().unwrap_or_default();
        let thickness = opt(m.thickness.map(|t| t * scale));
        for (kind, ps) in families(&s.parts) {
            let len: f64 = ps.iter().map(|p| p.cutting_length()).sum();
            let area: f64 = ps.iter().map(|p| p.area()).sum();
            let mass = m.mass_kg(area, model);
            mass_missing |= mass.is_none();
            mass_known |= mass.is_some();
            parts_mass += mass.unwrap_or(0.0);
            parts_n += ps.len();
            parts_len += len;
            parts_area += area;
            let types = crate::types::part_types(&ps, type_tolerance);
            rows.push(row(
                ["part", kind, "", &s.set, &material, &thickness],
                ps.len(),
                num(len),
                num(area),
                opt(mass),
                format!(
                    "cutting length and flat area of the parts; {} types within {tol_text} (turned, never mirrored)",
                    types.members.len()
                ),
            ));
            for (t, members) in types.members.iter().enumerate() {
                let of = || members.iter().map(|&i| ps[i]);
                let area: f64 = of().map(FlatPart::area).sum();
                let ids: Vec<&str> = of().map(|p| p.id.as_str()).collect();
                rows.push(row(
                    [
                        "part type",
                        kind,
                        &type_name(t, types.members.len()),
                        &s.set,
                        &material,
                        &thickness,
                    ],
                    members.len(),
                    num(of().map(FlatPart::cutting_length).sum()),
                    num(area),
                    opt(m.mass_kg(area, model)),
                    ids.join(";"),
                ));
            }
        }
        // Per stock size in order of first use: count, cutting length, bought area.
        let mut sizes: Vec<([f64; 2], usize, f64)> = Vec::new();
        let cutting = crate::per_sheet_cutting_length(&s.layout, &s.parts);
        for (i, wh) in s.layout.sheet_sizes.iter().enumerate() {
            match sizes.iter_mut().find(|(x, _, _)| x == wh) {
                Some((_, n, c)) => {
                    *n += 1;
                    *c += cutting[i];
                }
                None => sizes.push((*wh, 1, cutting[i])),
            }
        }
        for ([w, h], n, c) in sizes {
            let area = n as f64 * w * h;
            let mass = m.mass_kg(area, model);
            mass_missing |= mass.is_none();
            sheets_mass += mass.unwrap_or(0.0);
            sheets_n += n;
            sheets_len += c;
            sheets_area += area;
            rows.push(row(
                ["sheet", &size(w, h), "", &s.set, &material, &thickness],
                n,
                num(c),
                num(area),
                opt(mass),
                "sheets to buy; cutting length on them, their whole area".into(),
            ));
        }
    }
    if let Some(b) = beams {
        rows.push(row(
            ["beam", "hex-dual beam", "", "", "", ""],
            b.beams.len(),
            num(b.beams.iter().map(|x| x.length).sum()),
            String::new(),
            String::new(),
            "node-to-node lengths; their plates are the `plate` parts".into(),
        ));
        for (item, types, ids, nodes) in [
            ("node", &b.node_types, b.node_type_ids(), &b.nodes),
            (
                "vertex node",
                &b.vertex_node_types,
                b.vertex_node_type_ids(),
                &b.vertex_nodes,
            ),
        ] {
            for (t, &count) in types.counts.iter().enumerate() {
                let valence = nodes[types.representatives[t]].members.len();
                rows.push(row(
                    [item, &ids.id(t), "", "", "", ""],
                    count,
                    String::new(),
                    String::new(),
                    String::new(),
                    format!("valence {valence}, tolerance {} deg", types.tolerance_deg),
                ));
            }
        }
    }
    let total_mass = |m: f64| if mass_known { num(m) } else { String::new() };
    let missing = if mass_missing && mass_known {
        "; some sets give no thickness or density: their mass is not in the sum"
    } else {
        ""
    };
    rows.push(row(
        ["total", "parts", "", "", "", ""],
        parts_n,
        num(parts_len),
        num(parts_area),
        total_mass(parts_mass),
        format!("all parts of all sheet sets{missing}"),
    ));
    rows.push(row(
        ["total", "sheets", "", "", "", ""],
        sheets_n,
        num(sheets_len),
        num(sheets_area),
        total_mass(sheets_mass),
        format!("all sheets to buy{missing}"),
    ));
    rows
}

/// `T1` … `T9`, `T01` … for up to 99 types, and so on: sorted as text, in count order.
fn type_name(t: usize, types: usize) -> String {
    format!("T{}", cpmesh_fab::IdFormat::number(t, types))
}

/// The rows of `bom.csv` for its PDF page: numbers to 3 digits, no note, and the
/// types of one part each folded into one row per family (`T12–T90`, one part
/// each), so a job of all-different panels does not print a page per panel.
fn pdf_rows(rows: &[Vec<String>]) -> Vec<Vec<String>> {
    let short = |r: &[String]| -> Vec<String> {
        r[..r.len() - 1]
            .iter()
            .map(|c| match c.parse::<f64>() {
                Ok(v) if c.contains('.') => format_number(v, 3),
                _ => c.clone(),
            })
            .collect()
    };
    let mut out: Vec<Vec<String>> = Vec::new();
    let mut i = 0;
    while i < rows.len() {
        let r = &rows[i];
        let single = |r: &Vec<String>| r[0] == "part type" && r[COUNT] == "1";
        if !single(r) {
            out.push(short(r));
            i += 1;
            continue;
        }
        let mut j = i;
        while j < rows.len() && single(&rows[j]) && rows[j][1] == r[1] && rows[j][3] == r[3] {
            j += 1;
        }
        let run = &rows[i..j];
        let sum = |c: usize| -> String {
            let v: Option<f64> = run.iter().map(|x| x[c].parse::<f64>().ok()).sum();
            v.map_or_else(String::new, |v| format_number(v, 3))
        };
        let mut folded = short(r);
        if run.len() > 1 {
            folded[2] = format!("{}–{} (1 part each)", r[2], run[run.len() - 1][2]);
            folded[COUNT] = run.len().to_string();
            for c in COUNT + 1..COUNT + 4 {
                folded[c] = sum(c);
            }
        }
        out.push(folded);
        i = j;
    }
    out
}

/// The rows of `bom_sheets.csv`.
fn sheet_rows(sets: &[Arc<CutSheets>], scale: f64) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for s in sets {
        let cutting = crate::per_sheet_cutting_length(&s.layout, &s.parts);
        let use_ = s.layout.sheet_use(&s.parts);
        for (i, u) in use_.iter().enumerate() {
            let ids: Vec<&str> = s
                .parts
                .iter()
                .zip(&s.layout.placements)
                .filter(|(_, pl)| pl.sheet == i)
                .map(|(p, _)| p.id.as_str())
                .collect();
            let area: f64 = s
                .parts
                .iter()
                .zip(&s.layout.placements)
                .filter(|(_, pl)| pl.sheet == i)
                .map(|(p, _)| p.area())
                .sum();
            rows.push(vec![
                s.set.clone(),
                s.folder.clone(),
                (i + 1).to_string(),
                num(u.width * scale),
                num(u.height * scale),
                u.parts.to_string(),
                ids.join(";"),
                num(cutting[i]),
                num(area),
                format!("{:.4}", u.use_fraction),
            ]);
        }
    }
    rows
}

impl Stage for Bom {
    fn name(&self) -> &'static str {
        "fab.bom"
    }
    fn summary(&self) -> &'static str {
        "Bill of materials of the job: parts, sheets to buy, beams and node types with counts, lengths, areas, masses; bom.csv, bom_sheets.csv, bom.pdf"
    }
    fn options(&self) -> &'static [OptionSpec] {
        BomOpts::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required(
                "sheets",
                ArtifactKind::Sheets,
                "sheet sets, e.g. [\"sheets\", \"plate_sheets\"] (cpmesh_plugin_sheets::CutSheets each)",
            )
            .many(),
            SlotSpec::optional(
                "beams",
                ArtifactKind::Beams,
                "hex-dual beams for the beam and node-type rows (cpmesh_plugin_beams::Beams)",
            ),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec!["bom.csv", "bom.pdf", "bom_sheets.csv"]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: BomOpts = ctx.options()?;
        let mut sets: Vec<Arc<CutSheets>> = Vec::new();
        for s in ctx.inputs::<CutSheets>("sheets")? {
            if !sets.iter().any(|x| Arc::ptr_eq(x, &s)) {
                sets.push(s);
            }
        }
        let beams = ctx.input_opt::<Beams>("beams")?;
        let (model, draw) = (ctx.unit(), ctx.export_unit());
        let (u, du) = (model.abbrev().to_owned(), draw.abbrev().to_owned());
        let rows = bom_rows(&sets, beams.as_deref(), model, draw, o.type_tolerance);
        let sheets = sheet_rows(&sets, model.factor_to(draw));

        let table = bom_table(&u, &du);
        let bytes = table.to_csv(&rows).map_err(StageError::other)?;
        ctx.write_documented("bom.csv", table.markdown(), |w| w.write_all(&bytes))?;
        let st = bom_sheets_table(&u, &du);
        let bytes = st.to_csv(&sheets).map_err(StageError::other)?;
        ctx.write_documented("bom_sheets.csv", st.markdown(), |w| w.write_all(&bytes))?;

        let title_block = TitleBlock {
            material: None,
            thickness: None,
            date: ctx.issue_date(),
            revision: ctx.revision().map(str::to_owned),
        };
        let mut pdf = PdfWriter::new(PdfOptions {
            project: ctx.project_name().to_owned(),
            units: draw,
            paper: match o.paper.as_str() {
                "a3" => Paper::A3Landscape,
                _ => Paper::A4Landscape,
            },
            title_block: title_block.clone(),
        });
        let set_lines: Vec<String> = sets
            .iter()
            .map(|s| {
                let m = &s.material;
                format!(
                    "sheet set {} ({}): {}, {}",
                    s.set,
                    if s.folder.is_empty() { "." } else { &s.folder },
                    m.name.as_deref().unwrap_or("material not given"),
                    m.thickness.map_or_else(
                        || "thickness not given".to_string(),
                        |t| format!("{} {du} thick", format_number(t * model.factor_to(draw), 3))
                    )
                )
            })
            .collect();
        let mut cover = vec![
            format!("Job: {}", ctx.project_name()),
            format!(
                "Date: {}",
                title_block.date.as_deref().unwrap_or("not dated")
            ),
            format!(
                "Revision: {}",
                title_block.revision.as_deref().unwrap_or("-")
            ),
            format!("Lengths and areas in {u}, thicknesses and stock sizes in {du}"),
        ];
        cover.extend(set_lines);
        pdf.add_front_text_page("Bill of materials", &cover);
        let header = table.header();
        pdf.add_front_table_page(
            "Bill of materials",
            &header[..header.len() - 1],
            &pdf_rows(&rows),
        );
        let sheet_header = st.header();
        let sheet_short: Vec<Vec<String>> = sheets
            .iter()
            .map(|r| {
                let mut r = r.clone();
                r.remove(6); // part ids: in bom_sheets.csv
                r.into_iter()
                    .map(|c| match c.parse::<f64>() {
                        Ok(v) if c.contains('.') => format_number(v, 3),
                        _ => c,
                    })
                    .collect()
            })
            .collect();
        let mut sh: Vec<&str> = sheet_header.clone();
        sh.remove(6);
        pdf.add_front_table_page("Sheets", &sh, &sheet_short);
        let pdf_bytes = pdf.to_bytes().map_err(StageError::other)?;
        ctx.write_bytes("bom.pdf", &pdf_bytes)?;
        for f in ["bom.pdf", "bom.csv", "bom_sheets.csv"] {
            ctx.deliver(Recipient::Workshop, f);
        }

        let total = rows
            .iter()
            .rev()
            .find(|r| r[0] == "total" && r[1] == "parts");
        if let Some(t) = total {
            ctx.metric("bom_parts", t[COUNT].parse::<usize>().unwrap_or(0));
            ctx.metric("cutting_length", t[COUNT + 1].parse::<f64>().unwrap_or(0.0));
        }
        ctx.metric("sheet_sets", sets.len());
        // Per sheet set and part family: parts and part types.
        #[derive(serde::Serialize)]
        struct FamilyTypes<'a> {
            sheet_set: &'a str,
            family: &'a str,
            parts: usize,
            types: usize,
        }
        let types: Vec<FamilyTypes<'_>> = rows
            .iter()
            .filter(|r| r[0] == "part")
            .map(|r| FamilyTypes {
                sheet_set: &r[3],
                family: &r[1],
                parts: r[COUNT].parse().unwrap_or(0),
                types: rows
                    .iter()
                    .filter(|x| x[0] == "part type" && x[1] == r[1] && x[3] == r[3])
                    .count(),
            })
            .collect();
        ctx.metric("part_types", types);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(item: &str, family: &str, ty: &str, count: usize, len: f64, area: f64) -> Vec<String> {
        let mut r: Vec<String> = [item, family, ty, "sheets", "alu", "3"]
            .iter()
            .map(|s| (*s).to_owned())
            .collect();
        r.extend([
            count.to_string(),
            num(len),
            num(area),
            String::new(),
            "P1;P2".into(),
        ]);
        r
    }

    /// The PDF folds a family's types of one part each into one row whose count and
    /// sums are theirs, keeps larger types and other rows, and drops the note column.
    #[test]
    fn one_part_types_fold_into_one_pdf_row_with_their_sums() {
        let rows = vec![
            row("part", "panel", "", 5, 10.5, 2.5),
            row("part type", "panel", "T1", 2, 4.5, 1.25),
            row("part type", "panel", "T2", 1, 2.0, 0.5),
            row("part type", "panel", "T3", 1, 2.0, 0.5),
            row("part type", "panel", "T4", 1, 2.0, 0.25),
            row("part type", "plate", "T1", 1, 1.0, 0.125),
            row("total", "parts", "", 6, 11.5, 2.625),
        ];
        let pdf = pdf_rows(&rows);
        let cells = |r: &Vec<String>| (r[2].clone(), r[COUNT].clone(), r[COUNT + 1].clone());
        let got: Vec<_> = pdf.iter().map(cells).collect();
        assert_eq!(
            got,
            [
                ("".into(), "5".into(), "10.5".into()),
                ("T1".into(), "2".into(), "4.5".into()),
                ("T2–T4 (1 part each)".into(), "3".into(), "6".into()),
                // Another family's single type is its own row, not folded in.
                ("T1".into(), "1".into(), "1".into()),
                ("".into(), "6".into(), "11.5".into()),
            ]
        );
        assert_eq!(pdf[2][COUNT + 2], "1.25");
        assert!(pdf.iter().all(|r| r.len() == rows[0].len() - 1));
    }
}
