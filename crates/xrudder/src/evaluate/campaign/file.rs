//! The campaign file's schema (docs/campaigns.md): what serde reads, before any check.
//! Enumerated keys are typed, so an unknown value is refused by the parser with the valid
//! ones and the dotted key.

use serde::Deserialize;
use xrudder_core::allocation::Method;

use crate::sim::controllers::ControllerKind;

/// `sampling.method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub(super) enum MethodName {
    #[default]
    Grid,
    Random,
    LatinHypercube,
}

/// `factors[k].perturbation`, `correlated[k].perturbation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Perturbation {
    /// x (1 + v): v is a fraction (0.1 is +10 %).
    #[default]
    Relative,
    /// x v: v is a factor (1 is the nominal).
    Scale,
    /// x + v, in the quantity's units.
    Absolute,
    /// v: the value itself.
    Set,
}

impl Perturbation {
    /// The perturbed value of nominal `x` for sample value `v`.
    pub fn apply(self, x: f64, v: f64) -> f64 {
        match self {
            Perturbation::Relative => x * (1.0 + v),
            Perturbation::Scale => x * v,
            Perturbation::Absolute => x + v,
            Perturbation::Set => v,
        }
    }

    /// The sample value that leaves the quantity at its nominal value (`None` for `set`).
    pub fn nominal(self) -> Option<f64> {
        match self {
            Perturbation::Relative | Perturbation::Absolute => Some(0.0),
            Perturbation::Scale => Some(1.0),
            Perturbation::Set => None,
        }
    }

    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            Perturbation::Relative => "relative",
            Perturbation::Scale => "scale",
            Perturbation::Absolute => "absolute",
            Perturbation::Set => "set",
        }
    }
}

/// `factors[k].distribution`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum DistributionName {
    Uniform,
    Normal,
    TruncatedNormal,
}

/// `factors[k].levels[j].mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum FaultModeName {
    Stuck,
    Floating,
    Effectiveness,
    Slow,
}

/// `factors[k].levels[j].known`: how the controller learns of the fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Knowledge {
    /// Declared to the controller when it happens.
    #[default]
    Declared,
    /// Never declared; the fault detector (the scenario's, or the default one) may find it.
    Detected,
    /// Never declared and no detector.
    Blind,
}

impl Knowledge {
    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            Knowledge::Declared => "declared",
            Knowledge::Detected => "detected",
            Knowledge::Blind => "blind",
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CampaignFile {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) scenarios: Vec<String>,
    pub(super) controllers: Vec<ControllerKind>,
    #[serde(default)]
    pub(super) allocators: Vec<Method>,
    pub(super) seeds: Option<u64>,
    #[serde(default)]
    pub(super) redesign: bool,
    pub(super) duration_s: Option<f64>,
    pub(super) settle_s: Option<f64>,
    #[serde(default)]
    pub(super) sampling: SamplingFile,
    #[serde(default)]
    pub(super) factors: Vec<FactorFile>,
    #[serde(default)]
    pub(super) correlated: Vec<CorrelatedFile>,
    #[serde(default)]
    pub(super) success: SuccessFile,
    #[serde(default)]
    pub(super) criteria: Vec<CriterionFile>,
    pub(super) search: Option<SearchFile>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct SamplingFile {
    #[serde(default)]
    pub(super) method: MethodName,
    pub(super) samples: Option<u64>,
    pub(super) seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FactorFile {
    pub(super) name: Option<String>,
    pub(super) quantity: Option<String>,
    pub(super) group: Option<String>,
    #[serde(default)]
    pub(super) each: bool,
    pub(super) perturbation: Option<Perturbation>,
    pub(super) values: Option<Vec<f64>>,
    pub(super) distribution: Option<DistributionName>,
    pub(super) low: Option<f64>,
    pub(super) high: Option<f64>,
    pub(super) mean: Option<f64>,
    pub(super) sd: Option<f64>,
    pub(super) levels: Option<Vec<LevelFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LevelFile {
    pub(super) name: Option<String>,
    #[serde(default)]
    pub(super) fins: Vec<i64>,
    pub(super) mode: Option<FaultModeName>,
    pub(super) angle_deg: Option<f64>,
    pub(super) factor: Option<f64>,
    pub(super) rate_factor: Option<f64>,
    pub(super) lag_factor: Option<f64>,
    pub(super) time_s: Option<f64>,
    #[serde(default)]
    pub(super) known: Knowledge,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CorrelatedFile {
    pub(super) name: String,
    pub(super) quantities: Vec<String>,
    pub(super) perturbation: Option<Perturbation>,
    pub(super) mean: Vec<f64>,
    pub(super) covariance: Vec<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SuccessFile {
    #[serde(default = "yes")]
    pub(super) lost_control: bool,
    #[serde(default)]
    pub(super) tracking_degraded: bool,
}

impl Default for SuccessFile {
    fn default() -> Self {
        SuccessFile {
            lost_control: true,
            tracking_degraded: false,
        }
    }
}

fn yes() -> bool {
    true
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CriterionFile {
    pub(super) name: Option<String>,
    pub(super) metric: String,
    pub(super) max: Option<f64>,
    pub(super) min: Option<f64>,
    pub(super) relative_to: Option<Method>,
    pub(super) margin: Option<f64>,
    pub(super) floor: Option<f64>,
    pub(super) controllers: Option<Vec<ControllerKind>>,
    pub(super) allocators: Option<Vec<Method>>,
    pub(super) scenarios: Option<Vec<String>>,
    pub(super) levels: Option<std::collections::BTreeMap<String, Vec<String>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SearchFile {
    pub(super) factor: String,
    pub(super) low: f64,
    pub(super) high: f64,
    pub(super) steps: Option<u32>,
    pub(super) seeds: Option<u64>,
}
