//! `baselines:` — the paper's comparisons.

use schemars::JsonSchema;
use serde::Deserialize;

/// A baseline variant to train and compare against ZeroBot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// ZB-NoPrior: a watertight Poisson surface from the single-view cloud; no 3D prior. Needs
    /// `object.view`.
    ZbNoprior,
    /// ACDC-NN: the nearest mesh of a mesh library, scaled and posed by ICP. Needs `object.view`.
    AcdcNn,
    /// Oracle: the reference (scanned) mesh. Needs `object.mesh.reference`.
    OracleMesh,
    /// NoContAct: a Cartesian policy from a home pose, no contact action space.
    Nocontact,
    /// NoContAct-Rew: NoContAct plus a gripper–object contact reward.
    NocontactRew,
    /// TrajOpt-Rew: open-loop CEM with covariance clamping, with the contact reward.
    TrajoptRew,
    /// CRL-Octree: contact location chosen by coarse-to-fine zoom over an octree.
    CrlOctree,
    /// ZeroBot-Dir: direct actions instead of residuals on the goal flow.
    ZerobotDir,
}

impl Baseline {
    pub const ALL: [Baseline; 8] = [
        Baseline::ZbNoprior,
        Baseline::AcdcNn,
        Baseline::OracleMesh,
        Baseline::Nocontact,
        Baseline::NocontactRew,
        Baseline::TrajoptRew,
        Baseline::CrlOctree,
        Baseline::ZerobotDir,
    ];

    /// The name used in task files and plans.
    pub const fn as_str(self) -> &'static str {
        match self {
            Baseline::ZbNoprior => "zb_noprior",
            Baseline::AcdcNn => "acdc_nn",
            Baseline::OracleMesh => "oracle_mesh",
            Baseline::Nocontact => "nocontact",
            Baseline::NocontactRew => "nocontact_rew",
            Baseline::TrajoptRew => "trajopt_rew",
            Baseline::CrlOctree => "crl_octree",
            Baseline::ZerobotDir => "zerobot_dir",
        }
    }
}
