//! What a stage reports, declared once: [`Metrics`] (a struct of numbers that are the
//! manifest's metrics and the rows of the report's quantity/value table) and
//! [`CsvRow`] (a struct that is one row of a CSV table and documents its columns).
//! Both are derived; see the derives' docs at [`derive@Metrics`] and [`derive@CsvRow`].

use serde::Serialize;

use crate::context::StageContext;

/// A metric's value as the manifest stores it.
pub type MetricValue = serde_json::Value;

/// `value` as the manifest stores it (what [`StageContext::metric`] records).
pub fn metric_value(value: &impl Serialize) -> MetricValue {
    serde_json::to_value(value)
        .unwrap_or_else(|e| serde_json::Value::String(format!("<unserializable: {e}>")))
}

/// A stage's numbers: each field one manifest metric, the labelled ones also a row of
/// the report's quantity/value table. Derive it (`#[derive(Metrics)]`).
pub trait Metrics {
    /// (name, value) of every metric, in field order; an `Option` field that is
    /// `None` is left out.
    fn metrics(&self) -> Vec<(&'static str, MetricValue)>;
    /// `[label, shown value]` of every field with a `label`, in field order.
    fn quantities(&self) -> Vec<Vec<String>>;
    /// Record every metric in the stage's manifest entry (a name recorded before is
    /// replaced in place, as [`StageContext::metric`] does).
    fn record(&self, ctx: &mut StageContext<'_>) {
        for (name, value) in self.metrics() {
            ctx.metric(name, value);
        }
    }
}

impl<T: Metrics + ?Sized> Metrics for &T {
    fn metrics(&self) -> Vec<(&'static str, MetricValue)> {
        (**self).metrics()
    }
    fn quantities(&self) -> Vec<Vec<String>> {
        (**self).quantities()
    }
}

/// One row of a CSV table: each field one column, named after the field (or
/// `#[column(name = "..")]`, where `{units}` stands for the project unit), its doc
/// comment the column's entry in the data dictionary. Derive it (`#[derive(CsvRow)]`).
pub trait CsvRow {
    /// (name, doc) of every column, in field order, `{units}` replaced by `units`.
    fn columns(units: &str) -> Vec<(String, String)>;
    /// The row's cells as written (each field through its `fmt`, `Display` by
    /// default; an `Option` that is `None` is an empty cell).
    fn cells(&self) -> Vec<String>;
}
