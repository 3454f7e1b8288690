//! `report.html`: one file with the viewer (three.js, its GLTFLoader and OrbitControls,
//! bundled and minified in `viewer/dist/viewer.min.js`, rebuilt by `npm run build` in
//! `viewer/`), the job's glTF model gzipped and in base64 and its summary as JSON. It
//! loads nothing from the network, so it opens from the file system and travels as an
//! attachment. The model is the same bytes as `model.glb`; gzip takes its JSON (a node,
//! mesh and accessor with properties per part, ~90 % of a large model) down about 9
//! times, and the browser inflates it with its `DecompressionStream` (Chromium 80,
//! Firefox 113, Safari 16.4 and later).

use base64::Engine as _;
use serde::Serialize;

/// The viewer script (three.js r188, MIT, © three.js authors: see `THREE_LICENSE`).
const VIEWER_JS: &str = include_str!("../viewer/dist/viewer.min.js");
/// three.js's license, carried in the report beside the code it covers.
const THREE_LICENSE: &str = include_str!("../viewer/dist/THREE-LICENSE");

/// What the report shows beside the view.
#[derive(Clone, Debug, Default, Serialize)]
pub struct JobSummary {
    pub project: String,
    pub description: Option<String>,
    /// The project's length unit (the tables' lengths are in it; the model is in m).
    pub units: String,
    pub stages: Vec<StageSummary>,
    /// (stage id, message)
    pub warnings: Vec<(String, String)>,
}

/// One stage's summary lines: (label, value as the console shows it).
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageSummary {
    pub id: String,
    pub run: String,
    pub items: Vec<(String, String)>,
}

const STYLE: &str = r#"
html, body { margin: 0; height: 100%; font: 13px/1.35 system-ui, sans-serif; color: #222; }
body { display: flex; }
#side { width: 400px; overflow-y: auto; padding: 10px 12px; box-sizing: border-box; border-right: 1px solid #ccc; background: #fafafa; }
#view { flex: 1; position: relative; min-width: 0; }
h1 { font-size: 17px; margin: 0 0 4px; } h2 { font-size: 13px; margin: 12px 0 4px; }
.desc { color: #555; margin: 0 0 8px; }
table { border-collapse: collapse; width: 100%; } th, td { text-align: left; padding: 1px 4px; vertical-align: top; }
th { font-weight: normal; color: #555; width: 55%; } td { overflow-wrap: anywhere; }
table.part td { font-family: ui-monospace, monospace; }
#layers label { display: block; } .swatch { display: inline-block; width: 10px; height: 10px; margin: 0 5px; border: 1px solid #0003; }
#legend .entry { display: inline-block; margin-right: 8px; white-space: nowrap; }
.warnings p { color: #a04000; margin: 2px 0; } .missing { color: #b00; } .hint { color: #777; }
#cpmesh-status { display: none; }
"#;

/// The report for a model (a glTF binary) and a summary.
/// `model_glb` gzipped (default level; no file name or time in the header, so the
/// same model gives the same bytes).
fn gzip(bytes: &[u8]) -> Vec<u8> {
    use std::io::Write as _;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing to a Vec cannot fail.
    e.write_all(bytes).expect("gzip into memory");
    e.finish().expect("gzip into memory")
}

pub fn report_html(model_glb: &[u8], summary: &JobSummary) -> String {
    let model = base64::engine::general_purpose::STANDARD.encode(gzip(model_glb));
    // `</` cannot end the script element early inside JSON written as `<\/`.
    let summary_json = serde_json::to_string(summary)
        .unwrap_or_else(|_| "{}".into())
        .replace("</", "<\\/");
    let title = escape(&summary.project);
    let license = THREE_LICENSE.replace("*/", "* /");
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="cpmesh">
<title>{title} — cpmesh report (loading)</title>
<style>{STYLE}</style>
</head>
<body>
<div id="side">
  <div id="summary"></div>
  <h2>layers</h2><div id="layers"></div>
  <h2>colour by</h2><select id="colour-by"></select><div id="legend"></div>
  <h2>search</h2><form id="search-form"><input id="search" placeholder="part id, e.g. P12" size="18"> <button>find</button></form>
  <h2>part</h2><div id="info"></div>
  <p class="hint">Drag to turn, right-drag to pan, wheel to zoom. Model in metres.</p>
</div>
<div id="view"></div>
<pre id="cpmesh-status">{{"ok":false,"error":"the viewer did not start (JavaScript off, or WebGL missing)"}}</pre>
<script id="cpmesh-summary" type="application/json">{summary_json}</script>
<script id="cpmesh-model" type="application/octet-stream" data-encoding="gzip">{model}</script>
<script>
/* three.js (bundled below with its GLTFLoader and OrbitControls):
{license}*/
{VIEWER_JS}
</script>
</body>
</html>
"#
    )
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_embeds_model_summary_viewer_and_license_and_nothing_remote() {
        let summary = JobSummary {
            project: "a <b> job".into(),
            warnings: vec![("cp".into(), "bad </script> text".into())],
            ..Default::default()
        };
        let html = report_html(b"glTF-bytes", &summary);
        assert!(
            html.contains(&base64::engine::general_purpose::STANDARD.encode(gzip(b"glTF-bytes")))
        );
        assert_eq!(embedded_model(&html), b"glTF-bytes");
        assert!(html.contains("a &lt;b&gt; job"));
        assert!(html.contains("The MIT License"), "three.js license");
        // The only `</script>` tags are the three that close the elements.
        assert_eq!(html.matches("</script>").count(), 3);
        // Offline: no script, style or model is fetched from anywhere.
        for remote in [
            "src=\"http",
            "href=\"http",
            "import(",
            "fetch(\"http",
            "<link",
        ] {
            assert!(!html.contains(remote), "{remote}");
        }
    }

    /// The model a report embeds, decoded and inflated as the viewer does.
    fn embedded_model(html: &str) -> Vec<u8> {
        use std::io::Read as _;
        let b64 = html
            .split("data-encoding=\"gzip\">")
            .nth(1)
            .and_then(|s| s.split("</script>").next())
            .expect("the model script");
        let gz = base64::engine::general_purpose::STANDARD
            .decode(b64.trim())
            .unwrap();
        let mut out = Vec::new();
        flate2::read::GzDecoder::new(&gz[..])
            .read_to_end(&mut out)
            .unwrap();
        out
    }
}
