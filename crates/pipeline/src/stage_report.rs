//! What a run reports of each stage, and which metrics its console summary shows.

use crate::context::{FileRecord, Recipient, WARNINGS};
use crate::ids::StageId;

/// What one stage did.
#[derive(Clone, Debug)]
pub struct StageReport {
    pub id: StageId,
    pub name: &'static str,
    pub metrics: Vec<(String, serde_json::Value)>,
    pub files: Vec<FileRecord>,
    /// What the stage named as deliverables (see
    /// [`StageContext::deliver`](crate::StageContext::deliver)).
    pub deliveries: Vec<(Recipient, String)>,
    pub seconds: f64,
}

/// Every warning of the stages: (stage id, message), in stage order.
pub(crate) fn warnings_of(stages: &[StageReport]) -> Vec<(&StageId, String)> {
    stages
        .iter()
        .flat_map(|s| {
            s.metrics
                .iter()
                .filter(|(k, _)| k == WARNINGS)
                .flat_map(move |(_, v)| match v {
                    serde_json::Value::Array(list) => list
                        .iter()
                        .map(|w| {
                            (
                                &s.id,
                                w.as_str().map_or_else(|| w.to_string(), str::to_string),
                            )
                        })
                        .collect::<Vec<_>>(),
                    other => vec![(&s.id, other.to_string())],
                })
        })
        .collect()
}

/// A metric the console summary shows when a stage reports it (by name, whatever
/// the stage: a new stage gets into the summary by using one of these names).
#[derive(Clone, Copy, Debug)]
pub struct SummaryMetric {
    pub key: &'static str,
    pub label: &'static str,
    pub format: SummaryFormat,
}

/// How a summary value is printed.
#[derive(Clone, Copy, Debug)]
pub enum SummaryFormat {
    /// As in the manifest.
    Plain,
    /// A small error measure: `1.2e-15`.
    Scientific,
    /// A fraction as a percentage: `78.7 %`.
    Percent,
}

impl SummaryFormat {
    pub(crate) fn show(self, v: &serde_json::Value) -> String {
        match (self, v.as_f64()) {
            (SummaryFormat::Scientific, Some(x)) => format!("{x:.1e}"),
            (SummaryFormat::Percent, Some(x)) => format!("{:.1} %", 100.0 * x),
            _ => match v.as_str() {
                Some(text) => text.to_owned(),
                None => v.to_string(),
            },
        }
    }
}

/// The metrics of the console summary, in the order shown.
pub const SUMMARY_METRICS: &[SummaryMetric] = &[
    SummaryMetric {
        key: "converged",
        label: "converged",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "delta_bp",
        label: "δ_bp",
        format: SummaryFormat::Scientific,
    },
    SummaryMetric {
        key: "node_types",
        label: "node types",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "vertex_node_types",
        label: "vertex node types",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "parts",
        label: "parts",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "sheets",
        label: "sheets",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "sheets_to_buy",
        label: "to buy",
        format: SummaryFormat::Plain,
    },
    SummaryMetric {
        key: "bought_material_use",
        label: "bought sheet area used",
        format: SummaryFormat::Percent,
    },
    SummaryMetric {
        key: "material_use",
        label: "usable area used",
        format: SummaryFormat::Percent,
    },
];
