//! The part tables (CSV files with an `id` column) of a run, looked up by part id.
//!
//! A part's properties in the glTF and the report are the rows of the tables that name
//! its id: `fab/panels.csv` and `fab/panels/parts.csv` for a panel `P001` of
//! `fab/panels.obj`, `beams/beams.csv` and `fab/plates/parts.csv` for a beam plate. When
//! tables of the same file name in different folders both have the id (a config with a
//! `bump/` and a `saddle/` branch has two `parts.csv`), the one whose folder shares the
//! longest leading part with the OBJ file's folder is taken.
//!
//! Lines starting with `#` are skipped, so tables with comment lines above their header
//! read as well as plain RFC 4180 tables.

use std::collections::BTreeMap;

use serde_json::{Map, Value};

use crate::ReportError;

/// One table: its path in the output folder and its rows by id.
#[derive(Clone, Debug)]
struct Table {
    path: String,
    rows: BTreeMap<String, Map<String, Value>>,
}

/// Every part table of a run.
#[derive(Clone, Debug, Default)]
pub struct PartTables {
    tables: Vec<Table>,
}

impl PartTables {
    /// Add a CSV file (`path` relative to the output folder, `/`-separated). A table
    /// without an `id` column is not a part table and is left out.
    pub fn add_csv(&mut self, path: &str, text: &str) -> Result<(), ReportError> {
        let err = |source: csv::Error| ReportError::Csv {
            file: path.to_string(),
            source,
        };
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let headers = reader.headers().map_err(err)?.clone();
        let Some(id_col) = headers.iter().position(|h| h == "id") else {
            return Ok(());
        };
        let mut rows = BTreeMap::new();
        for record in reader.records() {
            let record = record.map_err(err)?;
            let Some(id) = record.get(id_col).filter(|id| !id.is_empty()) else {
                continue;
            };
            let mut row = Map::new();
            for (k, (name, value)) in headers.iter().zip(record.iter()).enumerate() {
                if k == id_col || value.is_empty() || is_coordinate(name) {
                    continue;
                }
                row.insert(name.to_string(), cell_value(value));
            }
            rows.insert(id.to_string(), row);
        }
        self.tables.push(Table {
            path: path.to_string(),
            rows,
        });
        Ok(())
    }

    /// The properties of part `id` of the OBJ file `obj_path`: the promoted ones
    /// (see [`promote`]) and every matching row under `tables`, keyed by table path.
    pub fn properties(&self, obj_path: &str, id: &str) -> Map<String, Value> {
        let obj_dir = folder(obj_path);
        // Per file name, the closest table that has the id.
        let mut chosen: BTreeMap<&str, (usize, &Table)> = BTreeMap::new();
        for t in &self.tables {
            if !t.rows.contains_key(id) {
                continue;
            }
            let name = t.path.rsplit('/').next().unwrap_or(&t.path);
            let shared = shared_folders(obj_dir, folder(&t.path));
            match chosen.get(name) {
                Some((best, _)) if *best >= shared => {}
                _ => {
                    chosen.insert(name, (shared, t));
                }
            }
        }
        let mut picked: Vec<&Table> = chosen.into_values().map(|(_, t)| t).collect();
        picked.sort_by(|a, b| a.path.cmp(&b.path));
        let mut tables = Map::new();
        for t in picked {
            tables.insert(t.path.clone(), Value::Object(t.rows[id].clone()));
        }
        let mut props = promote(&tables);
        // What is promoted is not repeated under `tables` (it is the bulk of a model's
        // JSON otherwise).
        let measure = props
            .get("flatness_measure")
            .and_then(Value::as_str)
            .map(str::to_string);
        for row in tables.values_mut().filter_map(Value::as_object_mut) {
            row.retain(|name, value| {
                !(PROMOTED.contains(&name.as_str())
                    || measure.as_deref() == Some(name.as_str())
                    || (DIMENSIONS.iter().any(|w| name.contains(w)) && value.is_number()))
            });
        }
        tables.retain(|_, row| row.as_object().is_some_and(|r| !r.is_empty()));
        if !tables.is_empty() {
            props.insert("tables".into(), Value::Object(tables));
        }
        props
    }
}

/// The properties every viewer can rely on, taken from the table rows by column name:
/// `type` (the part family: `kind`), `node_type` (a node's catalogue `type`), `sheet`,
/// `torsion_deg`, `flatness` (the first column measuring planarity or flattening, named
/// in `flatness_measure`) and `dimensions` (lengths, areas, radii, heights, thicknesses).
pub fn promote(tables: &Map<String, Value>) -> Map<String, Value> {
    let mut out = Map::new();
    let mut dimensions = Map::new();
    for row in tables.values().filter_map(Value::as_object) {
        for (name, value) in row {
            let key = match name.as_str() {
                "kind" => Some("type"),
                "type" => Some("node_type"),
                "sheet" => Some("sheet"),
                "torsion_deg" => Some("torsion_deg"),
                _ => None,
            };
            if let Some(key) = key {
                out.entry(key).or_insert_with(|| value.clone());
            } else if FLATNESS.iter().any(|w| name.contains(w)) && value.is_number() {
                if !out.contains_key("flatness") {
                    out.insert("flatness".into(), value.clone());
                    out.insert("flatness_measure".into(), Value::String(name.clone()));
                }
            } else if DIMENSIONS.iter().any(|w| name.contains(w)) && value.is_number() {
                dimensions
                    .entry(name.clone())
                    .or_insert_with(|| value.clone());
            }
        }
    }
    if !dimensions.is_empty() {
        out.insert("dimensions".into(), Value::Object(dimensions));
    }
    out
}

/// Columns taken as they are into a promoted property.
const PROMOTED: &[&str] = &["kind", "type", "sheet", "torsion_deg"];
/// Column names of a planarity or flattening measure.
const FLATNESS: &[&str] = &["planarity", "flatness", "flattening"];
/// Column names of a dimension.
const DIMENSIONS: &[&str] = &[
    "length",
    "area",
    "perimeter",
    "radius",
    "height",
    "thickness",
    "width",
];

/// A coordinate column (`x_m`, `normal_y`, `end_a_z_mm`, `cx_m`): positions are in the
/// geometry itself, and leaving them out keeps the model small.
fn is_coordinate(name: &str) -> bool {
    name.split('_')
        .any(|w| matches!(w, "x" | "y" | "z" | "cx" | "cy" | "cz" | "nx" | "ny" | "nz"))
}

/// Integers stay integers; other numbers are kept to 6 significant digits (the
/// tables keep every digit; the model is for looking at), everything else as text.
fn cell_value(text: &str) -> Value {
    if let Ok(i) = text.parse::<i64>() {
        return Value::from(i);
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => {
            let rounded: f64 = format!("{x:.5e}").parse().unwrap_or(x);
            Value::from(rounded)
        }
        _ => Value::String(text.to_string()),
    }
}

fn folder(path: &str) -> &str {
    path.rsplit_once('/').map_or("", |(d, _)| d)
}

/// How many leading folders two folder paths share.
fn shared_folders(a: &str, b: &str) -> usize {
    a.split('/')
        .zip(b.split('/'))
        .take_while(|(x, y)| x == y && !x.is_empty())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    const PANELS: &str = "# title line\n# columns:\n#   id: panel id\nid,face,area_m2,edge_1_length_m,x_m\nP001,1,0.15279721799618867,0.5934,1.5\nP002,2,0.2,0.6,2.5\n";
    const PARTS_BUMP: &str =
        "id,kind,sheet,x_m,y_m,rotation_deg,sheet_use\nP001,panel,5,1.2,0.5,60.0,0.8343\n";
    const PARTS_SADDLE: &str =
        "id,kind,sheet,x_m,y_m,rotation_deg,sheet_use\nP001,panel,9,1.2,0.5,60.0,0.8\n";
    const BEAMS: &str =
        "id,node_a,node_b,torsion_deg,plate_nonplanarity\nB1,N1,N2,4.2e-16,1.7e-16\n";

    #[test]
    fn rows_of_every_table_with_the_id_are_joined_and_promoted() {
        let mut t = PartTables::default();
        t.add_csv("bump/panels.csv", PANELS).unwrap();
        t.add_csv("bump/sheets/parts.csv", PARTS_BUMP).unwrap();
        t.add_csv("saddle/sheets/parts.csv", PARTS_SADDLE).unwrap();
        t.add_csv("bump/beams.csv", BEAMS).unwrap();
        let p = t.properties("bump/panels.obj", "P001");
        // The bump branch's sheet, not the saddle's: its folder is the closer one.
        assert_eq!(p["sheet"], 5);
        assert_eq!(p["type"], "panel");
        assert_eq!(p["dimensions"]["area_m2"], 0.152797);
        let tables = p["tables"].as_object().unwrap();
        assert_eq!(
            tables.keys().collect::<Vec<_>>(),
            ["bump/panels.csv", "bump/sheets/parts.csv"]
        );
        // Coordinates are left out, and what is promoted; the rest of the row is there.
        assert!(tables["bump/panels.csv"].get("x_m").is_none());
        assert!(tables["bump/panels.csv"].get("area_m2").is_none());
        assert!(tables["bump/sheets/parts.csv"].get("sheet").is_none());
        assert_eq!(tables["bump/panels.csv"]["face"], 1);
        assert_eq!(tables["bump/sheets/parts.csv"]["sheet_use"], 0.8343);
        let b = t.properties("bump/beams.obj", "B1");
        assert_eq!(b["torsion_deg"], 4.2e-16);
        assert_eq!(b["flatness"], 1.7e-16);
        assert_eq!(b["flatness_measure"], "plate_nonplanarity");
        assert!(t.properties("bump/panels.obj", "P404").is_empty());
    }

    #[test]
    fn a_table_without_id_column_is_not_a_part_table() {
        let mut t = PartTables::default();
        t.add_csv("h.csv", "gap_rel_lo,gap_rel_hi,count\n0,1,3\n")
            .unwrap();
        assert!(t.tables.is_empty());
    }

    #[test]
    fn a_broken_table_names_its_file() {
        let mut t = PartTables::default();
        let e = t
            .add_csv("fab/panels.csv", "id,a\nP1,1,2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fab/panels.csv"), "{e}");
    }
}
