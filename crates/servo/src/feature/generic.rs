//! A feature with a user-given value and interaction matrix (ViSP's `vpGenericFeature`).

use super::{Feature, Row};
use crate::error::ServoError;

/// A feature whose value and interaction matrix the user computes (for sensors or features this
/// crate does not model, e.g. a proximity sensor [6.103]). Its storage is allocated once, at
/// construction; [`set`](Self::set) copies into it.
#[derive(Debug, Clone, PartialEq)]
pub struct GenericFeature {
    value: Vec<f64>,
    rows: Vec<Row>,
    wrap: Vec<bool>,
}

impl GenericFeature {
    /// A feature of dimension `dim`, initialised to zero.
    pub fn new(dim: usize) -> Result<Self, ServoError> {
        if dim == 0 {
            return Err(ServoError::InvalidParameter {
                name: "generic feature",
                reason: "dimension 0".into(),
            });
        }
        Ok(Self { value: vec![0.0; dim], rows: vec![[0.0; 6]; dim], wrap: vec![false; dim] })
    }

    /// A feature holding `value` and `interaction` (one row per component).
    pub fn with(value: &[f64], interaction: &[Row]) -> Result<Self, ServoError> {
        let mut f = Self::new(value.len())?;
        f.set(value, interaction)?;
        Ok(f)
    }

    /// Marks component `i` as an angle: its error is wrapped into `(-pi, pi]`.
    pub fn set_angle(&mut self, i: usize, is_angle: bool) -> Result<(), ServoError> {
        let dim = self.value.len();
        *self.wrap.get_mut(i).ok_or(ServoError::Dimension {
            what: "generic feature component",
            expected: dim,
            got: i,
        })? = is_angle;
        Ok(())
    }

    /// Sets the value and the interaction matrix (no allocation).
    pub fn set(&mut self, value: &[f64], interaction: &[Row]) -> Result<(), ServoError> {
        let dim = self.value.len();
        if value.len() != dim {
            return Err(ServoError::Dimension {
                what: "generic feature value",
                expected: dim,
                got: value.len(),
            });
        }
        if interaction.len() != dim {
            return Err(ServoError::Dimension {
                what: "generic feature interaction rows",
                expected: dim,
                got: interaction.len(),
            });
        }
        if value.iter().chain(interaction.iter().flatten()).any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "generic feature" });
        }
        self.value.copy_from_slice(value);
        self.rows.copy_from_slice(interaction);
        Ok(())
    }

    /// Sets only the value (no allocation).
    pub fn set_value(&mut self, value: &[f64]) -> Result<(), ServoError> {
        let rows = std::mem::take(&mut self.rows);
        let r = self.set(value, &rows);
        self.rows = rows;
        r
    }
}

impl Feature for GenericFeature {
    fn dim(&self) -> usize {
        self.value.len()
    }
    fn value(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.value);
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let e = self.value[i] - desired.value.get(i).copied().unwrap_or(0.0);
            *o = if self.wrap[i] { super::wrap_angle(e) } else { e };
        }
    }
    fn interaction(&self, out: &mut [Row]) {
        out.copy_from_slice(&self.rows);
    }
}
