//! `goal:` and `stages:`.

use zerobot_spec::goal::{ContactType, GoalSpec, StageSpec};
use zerobot_spec::{Diagnostic, Sp};

use super::pose::pose;
use super::{Lowerer, check_name, check_unique_names};
use crate::defaults;
use crate::plan::{ContactKind, JointType, Pose, StageConfig, SuccessConfig};

pub(crate) fn lower_goal(lowerer: &mut Lowerer, goal: &GoalSpec) -> Option<Pose> {
    pose(lowerer, "`goal.relative_pose`", &goal.relative_pose)
}

/// The success region. `joint` is the articulation's joint type, if there is one.
pub(crate) fn lower_success(
    lowerer: &mut Lowerer,
    goal: &GoalSpec,
    joint: Option<JointType>,
) -> SuccessConfig {
    let success = &goal.success.value;
    let goal_span = goal.success.span;
    let criteria = [
        success.position_tolerance.is_some(),
        success.rotation_tolerance_deg.is_some(),
        success.mean_flow_below.is_some(),
        success.com_raised_at_least.is_some(),
        success.joint_at_least_deg.is_some(),
        success.joint_at_least_m.is_some(),
    ];
    if !criteria.iter().any(|c| *c) {
        lowerer.report(
            Diagnostic::new("compiler::no_success_criterion", goal_span, "`goal.success` names no criterion")
                .label("no success criterion")
                .help("give at least one of `position_tolerance`, `rotation_tolerance_deg`, `mean_flow_below`, `com_raised_at_least`, `joint_at_least_deg`, `joint_at_least_m`"),
        );
    }
    let joint_at_least = match (
        &success.joint_at_least_deg,
        &success.joint_at_least_m,
        joint,
    ) {
        (Some(deg), Some(m), _) => {
            lowerer.report(
                Diagnostic::new("compiler::joint_goal_conflict", m.span, "`goal.success` gives both `joint_at_least_deg` and `joint_at_least_m`")
                    .label("second joint criterion")
                    .related(deg.span, "first joint criterion")
                    .help("a joint is revolute (degrees) or prismatic (metres): keep the one that matches"),
            );
            None
        }
        (Some(value), None, None) | (None, Some(value), None) => {
            lowerer.report(
                Diagnostic::new("compiler::joint_goal_without_articulation", value.span, "a joint success criterion needs an `articulation`")
                    .label("no joint to measure")
                    .help("add an `articulation:` section naming the URDF and joint, or remove this criterion"),
            );
            None
        }
        (Some(deg), None, Some(JointType::Revolute)) => Some(deg.value.to_radians()),
        (None, Some(m), Some(JointType::Prismatic)) => Some(m.value),
        (Some(deg), None, Some(JointType::Prismatic)) => {
            wrong_joint_unit(lowerer, deg, "prismatic", "joint_at_least_m", "metres");
            None
        }
        (None, Some(m), Some(JointType::Revolute)) => {
            wrong_joint_unit(lowerer, m, "revolute", "joint_at_least_deg", "degrees");
            None
        }
        (None, None, _) => None,
    };
    SuccessConfig {
        position_tolerance: success.position_tolerance.as_ref().map(|v| v.value),
        rotation_tolerance: success
            .rotation_tolerance_deg
            .as_ref()
            .map(|v| v.value.to_radians()),
        mean_flow_below: success.mean_flow_below.as_ref().map(|v| v.value),
        com_raised_at_least: success.com_raised_at_least.as_ref().map(|v| v.value),
        joint_at_least,
    }
}

fn wrong_joint_unit(lowerer: &mut Lowerer, value: &Sp<f64>, joint: &str, key: &str, unit: &str) {
    lowerer.report(
        Diagnostic::new(
            "compiler::joint_goal_unit",
            value.span,
            format!("the articulation's joint is {joint}, so its goal is measured in {unit}"),
        )
        .label("wrong unit for this joint")
        .help(format!("write `{key}:` instead")),
    );
}

pub(crate) fn lower_stages(lowerer: &mut Lowerer, stages: &Sp<Vec<StageSpec>>) -> Vec<StageConfig> {
    if stages.value.is_empty() {
        lowerer.report(
            Diagnostic::new("compiler::no_stages", stages.span, "`stages` is empty")
                .label("no stage")
                .help("give at least one stage, e.g. `- {name: push, contacts: [push]}`"),
        );
    }
    check_unique_names(lowerer, "stage", stages.value.iter().map(|s| &s.name));
    stages
        .value
        .iter()
        .map(|stage| {
            check_name(lowerer, "the stage name", &stage.name);
            if stage.contacts.value.is_empty() {
                lowerer.report(
                    Diagnostic::new(
                        "compiler::empty_stage",
                        stage.contacts.span,
                        format!("stage `{}` allows no contact type", stage.name.value),
                    )
                    .label("no contact type")
                    .help("list the contact types this stage may sample: `push`, `grasp` or both"),
                );
            }
            let mut contacts: Vec<ContactKind> = Vec::new();
            for contact in &stage.contacts.value {
                let name = contact.value.as_str();
                let kind = match contact.value {
                    ContactType::Push => ContactKind::Push,
                    ContactType::Grasp => ContactKind::Grasp,
                };
                if contacts.contains(&kind) {
                    lowerer.report(
                        Diagnostic::new(
                            "compiler::duplicate_contact",
                            contact.span,
                            format!("stage `{}` lists `{name}` twice", stage.name.value),
                        )
                        .label("listed again")
                        .help("list each contact type once"),
                    );
                } else {
                    contacts.push(kind);
                }
            }
            StageConfig {
                name: stage.name.value.clone(),
                contacts,
                policy_steps: Lowerer::or(&stage.policy_steps, defaults::POLICY_STEPS),
            }
        })
        .collect()
}
