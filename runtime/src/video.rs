//! Frames of rollouts: an [`EpisodeObserver`] that renders a few envs of a vector env at every
//! start, contact and control step, from one camera. The binary tiles, labels and encodes them
//! (GIF, MP4); this module only decides what each frame shows.
//!
//! Frames come in slots, one per event of the run, and every recorded env has exactly one picture
//! in every slot (an env the event did not touch shows its last picture again), so the tiles of a
//! video stay in step.

use std::sync::Arc;

use crate::contact::Candidate;
use crate::error::BuildError;
use crate::learn::episodes::EpisodeObserver;
use crate::render::{Camera, ContactMark, EnvDrawer, RgbPicture};
use crate::vec_env::{StepResult, VecEnv};
use crate::world::Scene;

/// What a slot shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotKind {
    /// The first state of the episodes.
    Start,
    /// The gripper at the contacts just chosen (before the step that follows them).
    Contact,
    /// After a control step.
    Step,
}

/// One frame of every recorded env.
#[derive(Debug, Clone)]
pub struct Slot {
    pub kind: SlotKind,
    /// Control steps taken before this slot.
    pub step: u32,
    /// One picture per recorded env, in [`Recorder::envs`] order.
    pub pictures: Vec<Arc<RgbPicture>>,
    /// Per recorded env: the episode's outcome once it has ended (`Some(success)`).
    pub outcomes: Vec<Option<bool>>,
}

/// Records envs `envs` of the vector env it observes.
pub struct Recorder {
    drawer: EnvDrawer,
    scene: Arc<Scene>,
    camera: Camera,
    /// The envs recorded, by index in the vector env.
    pub envs: Vec<usize>,
    pub slots: Vec<Slot>,
    marks: Vec<Option<ContactMark>>,
    outcomes: Vec<Option<bool>>,
    /// Pictures of contacts chosen since the last step, per recorded env.
    pending: Vec<Option<Arc<RgbPicture>>>,
    step: u32,
}

impl Recorder {
    /// A recorder of `envs` (indices into the vector env) of `scene` from `camera`.
    pub fn new(
        scene: Arc<Scene>,
        camera: Camera,
        envs: Vec<usize>,
    ) -> Result<Recorder, BuildError> {
        let n = envs.len();
        Ok(Recorder {
            drawer: EnvDrawer::new(&scene)?,
            scene,
            camera,
            envs,
            slots: Vec::new(),
            marks: vec![None; n],
            outcomes: vec![None; n],
            pending: vec![None; n],
            step: 0,
        })
    }

    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    fn picture(&self, vec_env: &VecEnv, slot: usize) -> Option<Arc<RgbPicture>> {
        let env = vec_env.env(self.envs[slot]).ok()?;
        let drawing = self
            .drawer
            .draw(env, &self.scene, self.marks[slot].as_ref());
        Some(Arc::new(drawing.render(&self.camera)))
    }

    /// The last picture of recorded env `slot`, or a blank one.
    fn last(&self, slot: usize) -> Arc<RgbPicture> {
        self.slots
            .last()
            .and_then(|s| s.pictures.get(slot).cloned())
            .unwrap_or_else(|| {
                Arc::new(RgbPicture {
                    width: self.camera.width,
                    height: self.camera.height,
                    pixels: vec![0; (self.camera.width * self.camera.height * 3) as usize],
                })
            })
    }

    fn push(&mut self, kind: SlotKind, pictures: Vec<Arc<RgbPicture>>) {
        self.slots.push(Slot {
            kind,
            step: self.step,
            pictures,
            outcomes: self.outcomes.clone(),
        });
    }
}

impl EpisodeObserver for Recorder {
    fn started(&mut self, vec_env: &VecEnv) {
        self.marks.iter_mut().for_each(|m| *m = None);
        self.outcomes.iter_mut().for_each(|o| *o = None);
        self.pending.iter_mut().for_each(|p| *p = None);
        self.step = 0;
        let pictures = (0..self.envs.len())
            .map(|k| self.picture(vec_env, k).unwrap_or_else(|| self.last(k)))
            .collect();
        self.push(SlotKind::Start, pictures);
    }

    fn contact(&mut self, vec_env: &VecEnv, env: usize, candidate: &Candidate, _refused: bool) {
        let Some(k) = self.envs.iter().position(|&e| e == env) else {
            return;
        };
        self.marks[k] = Some(ContactMark {
            point: candidate.point,
            normal: candidate.normal,
        });
        self.pending[k] = self.picture(vec_env, k);
    }

    fn stepped(&mut self, vec_env: &VecEnv, live: &[usize], result: &StepResult) {
        if self.pending.iter().any(Option::is_some) {
            let pictures = (0..self.envs.len())
                .map(|k| self.pending[k].take().unwrap_or_else(|| self.last(k)))
                .collect();
            self.push(SlotKind::Contact, pictures);
        }
        self.step += 1;
        let mut pictures = Vec::with_capacity(self.envs.len());
        for k in 0..self.envs.len() {
            let env = self.envs[k];
            let stepped = live.contains(&env);
            if stepped && result.dones.get(env).copied().unwrap_or(false) {
                self.outcomes[k] = Some(result.infos.successes.get(env).copied().unwrap_or(false));
            }
            let picture = if stepped {
                self.picture(vec_env, k)
            } else {
                None
            };
            pictures.push(picture.unwrap_or_else(|| self.last(k)));
        }
        self.push(SlotKind::Step, pictures);
    }
}
