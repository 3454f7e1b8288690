//! Smaller sheets where they suffice: with a stock list of several sizes, a sheet whose
//! parts also fit on one smaller sheet is bought in that size.
//!
//! Why a pass after nesting: the sheet-by-sheet packer fills each sheet as well as it
//! can and only knows at the end how much is left for the last one. A shop buys whole
//! sheets, so a last sheet a third full costs a whole sheet; laid out again on the
//! smallest stock size that holds it, it costs what it needs. The pass never moves a
//! part to another sheet and never adds one, so the sheet count does not grow.

use super::{Layout, SheetSpec, StockSheet, construct};
use crate::FlatPart;

/// Sheet sizes not yet taken: `None` is unlimited.
struct Remaining {
    sizes: Vec<([f64; 2], Option<usize>)>,
}

impl Remaining {
    /// The stock list minus the sheets `layout` uses (sizes compared exactly: layouts
    /// copy their sizes from the stock list).
    fn after(stock: &[StockSheet], layout: &Layout) -> Self {
        let mut sizes: Vec<([f64; 2], Option<usize>)> = stock
            .iter()
            .map(|s| ([s.width, s.height], s.count))
            .collect();
        for used in &layout.sheet_sizes {
            if let Some((_, Some(n))) = sizes.iter_mut().find(|(s, _)| s == used) {
                *n = n.saturating_sub(1);
            }
        }
        Self { sizes }
    }

    /// Available sizes smaller in area than `than`, smallest first.
    fn smaller_than(&self, than: [f64; 2]) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = self
            .sizes
            .iter()
            .filter(|(s, n)| n.is_none_or(|n| n > 0) && s[0] * s[1] < than[0] * than[1])
            .map(|(s, _)| *s)
            .collect();
        out.sort_by(|a, b| (a[0] * a[1]).total_cmp(&(b[0] * b[1])));
        out
    }

    fn take(&mut self, size: [f64; 2]) {
        if let Some((_, Some(n))) = self.sizes.iter_mut().find(|(s, _)| *s == size) {
            *n -= 1;
        }
    }

    fn give_back(&mut self, size: [f64; 2]) {
        if let Some((_, Some(n))) = self.sizes.iter_mut().find(|(s, _)| *s == size) {
            *n += 1;
        }
    }
}

/// Moves every sheet of `layout` whose parts fit on one smaller available stock sheet
/// to the smallest such size, last sheet first (the emptiest, usually). Parts keep
/// their sheet; their placement on it is laid out again by the same packer.
pub(super) fn shrink_sheets(
    mut layout: Layout,
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
) -> Layout {
    if stock.len() < 2 {
        return layout;
    }
    let mut remaining = Remaining::after(stock, &layout);
    for sheet in (0..layout.sheets).rev() {
        let on_sheet: Vec<usize> = layout.parts_on_sheet(sheet).collect();
        let sub: Vec<FlatPart> = on_sheet.iter().map(|&i| parts[i].clone()).collect();
        let part_area: f64 = sub.iter().map(FlatPart::area).sum();
        for size in remaining.smaller_than(layout.sheet_sizes[sheet]) {
            if part_area > spec.usable_area_of(size) {
                continue;
            }
            let one = [StockSheet {
                width: size[0],
                height: size[1],
                count: None,
            }];
            let Ok(relaid) = construct(&sub, spec, &one, &mut |_| {}) else {
                continue;
            };
            if relaid.sheets != 1 {
                continue;
            }
            remaining.give_back(layout.sheet_sizes[sheet]);
            remaining.take(size);
            layout.sheet_sizes[sheet] = size;
            layout.rows[sheet] = relaid.rows[0];
            for (k, &i) in on_sheet.iter().enumerate() {
                layout.placements[i] = super::Placement {
                    sheet,
                    ..relaid.placements[k]
                };
            }
            break;
        }
    }
    layout
}
