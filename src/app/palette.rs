//! The colours every view uses for the four opacity states, the bit kinds of the tree strip and
//! the highlights, and the legend that explains them. Defined once so that the same state has
//! the same colour in the subdivision, the tree and the render.

use egui::Color32;

use crate::micromap::state::OpacityState;

/// Fill of a micro-triangle (or tree leaf) in `state`.
pub const fn state_color(state: OpacityState) -> Color32 {
    match state {
        OpacityState::Transparent => Color32::from_rgb(52, 58, 70),
        OpacityState::Opaque => Color32::from_rgb(70, 160, 80),
        OpacityState::UnknownTransparent => Color32::from_rgb(205, 150, 60),
        OpacityState::UnknownOpaque => Color32::from_rgb(200, 85, 70),
    }
}

/// Fill of a region that holds more than one state (shown coarser than it was baked).
pub const MIXED: Color32 = Color32::from_rgb(130, 100, 170);

/// The selected micro-triangle's outline and the selected point.
pub const SELECTED: Color32 = Color32::from_rgb(255, 255, 255);

/// What the pointer is over, in any view.
pub const HOVERED: Color32 = Color32::from_rgb(255, 230, 60);

/// The bird curve through the centroids.
pub const CURVE: Color32 = Color32::from_rgb(80, 200, 255);

/// A node bit in the tree strip (1 = internal).
pub const NODE_INTERNAL: Color32 = Color32::from_rgb(70, 110, 200);

/// A node bit in the tree strip (0 = leaf).
pub const NODE_LEAF: Color32 = Color32::from_rgb(150, 175, 225);

/// Bits read by the current look-up step.
pub const READ: Color32 = Color32::from_rgb(255, 230, 60);

/// Draws a swatch and name for each state (and the mixed colour when `with_mixed`).
pub fn state_legend(ui: &mut egui::Ui, with_mixed: bool) {
    ui.horizontal_wrapped(|ui| {
        for state in OpacityState::ALL {
            ui.horizontal(|ui| swatch(ui, state_color(state), &state.to_string()));
        }
        if with_mixed {
            ui.horizontal(|ui| swatch(ui, MIXED, "mixed (finer than shown)"));
        }
    });
}

/// One coloured square and its label.
pub fn swatch(ui: &mut egui::Ui, color: Color32, label: &str) {
    let size = egui::vec2(12.0, 12.0);
    let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
    ui.painter().rect_filled(rect, 2.0, color);
    ui.label(label);
}
