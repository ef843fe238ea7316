//! The transfer function's choice of what the model shows: its field, or a field derived from the
//! splines (ParaView's Mesh Quality and Gradient filters and a vector's magnitude, exact on the
//! spline:
//! [`isovox_core::derived`]). A new choice reloads the model through the scene's loading path
//! (its `model.derived`, so a saved scene shows the same) and fits the transfer function's
//! range to the new field, whose units differ; a load that fails keeps the shown model.

use crate::app::IsovoxApp;
use crate::reload::Reload;
use isovox_core::Model;
use isovox_core::derived::DerivedField;

/// The choice of what the colours show for `model` (the transfer function's header, as
/// ParaView's "Coloring"): the new choice where it changed.
pub fn colour_by(ui: &mut egui::Ui, model: &Model) -> Option<Option<DerivedField>> {
    let shown = model.derived.map(|d| d.field);
    let own = model.field_name.clone().unwrap_or_else(|| "field".into());
    let label = |d: Option<DerivedField>| match d {
        Some(d) => d.label(model),
        None => own.clone(),
    };
    // A model without a scalar field shows a derived one (its parameter w is not offered: the
    // loading path shows its vector's magnitude or its scaled Jacobian there).
    let own_field = model.has_field().then_some(None);
    let options: Vec<Option<DerivedField>> = own_field
        .into_iter()
        .chain(DerivedField::available(model).into_iter().map(Some))
        .collect();
    let mut choice = shown;
    egui::ComboBox::from_id_salt("isovox-derived")
        .selected_text(label(shown))
        .show_ui(ui, |ui| {
            for o in &options {
                ui.selectable_value(&mut choice, *o, label(*o));
            }
        })
        .response
        .on_hover_text("What the colours show: the field, or one derived from the splines");
    (choice != shown).then_some(choice)
}

impl IsovoxApp {
    /// Shows `d` (`None`: the model's own field, or a model without one its default): the model
    /// reloaded through the scene's loading path in the background ([`crate::reload`]), the
    /// transfer function refitted to its range.
    pub fn show_derived(&mut self, d: Option<DerivedField>) {
        let mut source = self.source_to_reload();
        *source.derived_mut() = d;
        self.start_reload(Reload::Derived(d), source);
    }
}
