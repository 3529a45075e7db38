//! Evidence images: the picture behind an element, re-drawn exactly as it was screened
//! (`kestrel_screener::evidence`), served at `GET /missions/{id}/elements/{task}/{element}/image`.
//!
//! - `view=best`: the accepted fine view of highest quality, from the seed of U0's screening of it.
//! - `view=coarse`: the survey image that gave the element its highest c_coarse, replayed from
//!   its shot (where the UAV stood), the elements screened with it (their detections, in order)
//!   and the on-board screening seed.
//!
//! Nothing is stored: an image costs the time to render it, and no space.

use std::path::PathBuf;
use std::sync::Mutex;

use kestrel_core::env::{ScreeningStage, screening_seed};
use kestrel_core::screening::ElementInView;
use kestrel_core::sphere::SphereGrid;
use kestrel_core::{MissionSpec, Vec3};
use kestrel_screener::detector::{Detector, DetectorOptions};
use kestrel_screener::evidence::{self, EvidenceRequest};
use serde::Deserialize;
use utoipa::{IntoParams, ToSchema};

use crate::error::ApiError;
use crate::store::{DetectionRecord, Store};

/// Which picture of an element.
#[derive(Clone, Copy, Debug, Default, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub(crate) enum ImageView {
    /// Its accepted fine view of highest quality.
    #[default]
    Best,
    /// The survey image that screened it with its highest c_coarse.
    Coarse,
}

/// The query of the image route.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub(crate) struct ImageParams {
    /// `best` (the default) or `coarse`.
    pub view: Option<ImageView>,
}

/// The detector whose boxes the pictures show: U0's own (`kestrel serve --screener onnx`),
/// loaded at the first picture and kept; none when U0 screens with the surrogate.
pub(crate) struct EvidenceDetector {
    /// The ONNX model, if U0 runs one.
    model: Option<PathBuf>,
    /// The loaded detector, shared by the pictures drawn one at a time.
    loaded: Mutex<Option<Detector>>,
}

impl EvidenceDetector {
    /// Draws with the detector in `model`, or with none.
    pub(crate) fn new(model: Option<PathBuf>) -> Self {
        EvidenceDetector { model, loaded: Mutex::new(None) }
    }

    /// What the pictures' scores come from, for the `X-Kestrel-Screener` header.
    pub(crate) fn name(&self) -> String {
        match &self.model {
            Some(path) => format!("onnx:{}", path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()),
            None => "surrogate".to_string(),
        }
    }

    /// Draws `request`, with the detector when there is one.
    fn draw(&self, mut request: EvidenceRequest<'_>) -> Result<Vec<u8>, ApiError> {
        let Some(model) = &self.model else {
            request.caption.push("surrogate scores: no detector".into());
            return evidence::draw(&request, None).map(|e| e.png).map_err(ApiError::internal);
        };
        let mut slot =
            self.loaded.lock().map_err(|_| ApiError::internal("the evidence detector's lock is poisoned"))?;
        if slot.is_none() {
            *slot = Some(Detector::load(model, DetectorOptions::default()).map_err(ApiError::internal)?);
        }
        evidence::draw(&request, slot.as_mut()).map(|e| e.png).map_err(ApiError::internal)
    }
}

/// A class's name and the highest of four confidences, as a caption shows them.
fn top(scores: &[f64; 4]) -> String {
    let k = kestrel_core::screening::top_class(scores);
    format!("{} {:.2}", k.name(), scores[k.index()])
}

/// Element `element` of task point `task` as the screener saw it from `camera`, with `quality`.
fn in_view(
    spec: &MissionSpec,
    grids: &[SphereGrid],
    task: u32,
    element: u32,
    quality: f64,
    camera: Vec3,
) -> ElementInView {
    let grid = &grids[task as usize];
    let e = element as usize;
    let unit = (camera - grid.point(e)).normalize();
    ElementInView {
        task,
        element,
        quality,
        view_local: grid.view_local(e, &unit),
        defect: spec.planted_defect(grids, task, element),
    }
}

/// The PNG of one element's picture in mission `id` (flown with episode seed `seed`).
pub(crate) async fn picture(
    store: &Store,
    detector: &std::sync::Arc<EvidenceDetector>,
    id: &str,
    seed: u64,
    spec: &MissionSpec,
    (task, element): (i64, i64),
    view: ImageView,
) -> Result<Vec<u8>, ApiError> {
    let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
    let Some(grid) = usize::try_from(task).ok().and_then(|t| grids.get(t)) else {
        let held = match grids.len() {
            0 => "no task points".to_string(),
            n => format!("task points 0 to {}", n - 1),
        };
        return Err(ApiError::not_found(format!("task {task}: the mission has {held}")));
    };
    if usize::try_from(element).map_or(true, |e| e >= grid.len()) {
        return Err(ApiError::not_found(format!(
            "element {element}: task point {task} has elements 0 to {}",
            grid.len() - 1
        )));
    }
    let (t, e) = (task as u32, element as u32);
    let cell = grid.id(e as usize);
    let mut caption = vec![format!("task {t} element {e} (b{} s{})", cell.band, cell.sector)];
    let (frame, index, seed) = match view {
        ImageView::Best => {
            let views: Vec<kestrel_core::env::AcceptedView> = store
                .fine_tasks(id)
                .await?
                .iter()
                .filter(|f| f.task == task && f.element == element)
                .flat_map(|f| {
                    serde_json::from_str::<Vec<kestrel_core::env::AcceptedView>>(&f.views_json).unwrap_or_default()
                })
                .collect();
            let Some((k, best)) =
                kestrel_screener::evidence::best_view(views.iter().map(|v| v.quality)).map(|k| (k, &views[k]))
            else {
                return Err(ApiError::not_found(format!(
                    "view=best: task {t} element {e} has no accepted fine view (try view=coarse)"
                )));
            };
            caption.push(format!("fine view {} of {}: U{} step {}", k + 1, views.len(), best.uav + 1, best.step));
            caption.push(format!("quality {:.2}, {:.0} deg off normal", best.quality, best.incidence_deg()));
            let element = ElementInView {
                task: t,
                element: e,
                quality: best.quality,
                view_local: best.view_local,
                defect: spec.planted_defect(&grids, t, e),
            };
            (vec![element], 0, best.seed)
        }
        ImageView::Coarse => {
            let Some(best) = store.best_detection(id, task, element).await? else {
                return Err(ApiError::not_found(format!("view=coarse: task {t} element {e} has no stored screening")));
            };
            let shot = store.shot(id, best.step, best.uav).await?.ok_or_else(|| {
                ApiError::not_found(format!(
                    "view=coarse: the shot of UAV {} at step {} is not stored (flown before shots were kept)",
                    best.uav, best.step
                ))
            })?;
            let camera = Vec3::new(shot.x, shot.y, shot.z);
            let rows: Vec<DetectionRecord> = store.image_detections(id, best.step, best.uav).await?;
            let index = rows.iter().position(|r| r.id == best.id).ok_or_else(|| {
                ApiError::internal(format!("detection {} is not among its image's detections", best.id))
            })?;
            // U0 checked every row against the image it screens when it stored them.
            let mut frame = Vec::with_capacity(rows.len());
            for r in &rows {
                if !usize::try_from(r.task).is_ok_and(|j| grids.get(j).is_some_and(|g| (r.element as usize) < g.len()))
                {
                    return Err(ApiError::internal(format!("stored detection {} is off the mission's grids", r.id)));
                }
                frame.push(in_view(spec, &grids, r.task as u32, r.element as u32, r.quality, camera));
            }
            let kind = if shot.fine { "close image" } else { "coarse" };
            caption.push(format!("{kind}: U{} step {}, {} in view", best.uav + 1, best.step, frame.len()));
            let scores = [best.crack, best.corrosion, best.loosening, best.deformation];
            caption.push(format!("quality {:.2}, c_coarse {:.2}", best.quality, best.c_coarse));
            caption.push(format!("screened: {}", top(&scores)));
            let seed = screening_seed(seed, best.step as u32, best.uav as usize, ScreeningStage::OnBoard);
            (frame, index, seed)
        }
    };
    let detector = detector.clone();
    tokio::task::spawn_blocking(move || detector.draw(EvidenceRequest { frame: &frame, index, seed, caption }))
        .await
        .map_err(ApiError::internal)?
}

#[cfg(test)]
mod tests {
    use super::*;
    use kestrel_core::policy::{GreedyFine, Policy};
    use kestrel_core::{Action, EnvOptions, Environment, Preset};

    #[test]
    fn a_coarse_image_is_replayed_from_its_shot_exactly_as_it_was_screened() {
        // What the image route rebuilds from the store (the shot's position, the image's
        // detections in order, the seed from the mission's) is the frame and seed the screener
        // was given: every element with the same view, quality and planted defect.
        let spec = Preset::Small.generate(4);
        let grids: Vec<SphereGrid> = spec.task_points.iter().map(SphereGrid::new).collect();
        let mut env = Environment::new(spec.clone(), EnvOptions::default()).unwrap();
        env.reset(4);
        let mut actions = vec![Action::default(); env.agents()];
        let mut checked = 0;
        while !env.done() && checked < 200 {
            GreedyFine.act(env.observations(), &mut actions);
            let step = env.steps();
            env.begin_step(&actions).unwrap();
            let frames: Vec<(usize, u64, Vec<ElementInView>)> =
                env.frames().map(|(i, seed, f)| (i, seed, f.to_vec())).collect();
            let mut screened = vec![Vec::new(); env.agents()];
            for (i, _, frame) in &frames {
                let shot = env.step_shots().iter().find(|s| s.uav as usize == *i).expect("a shot behind each frame");
                assert_eq!(shot.step, step);
                for e in frame {
                    let again = in_view(&spec, &grids, e.task, e.element, e.quality, shot.position);
                    assert!((again.view_local - e.view_local).norm() < 1e-12, "{again:?} vs {e:?}");
                    assert_eq!(again.defect, e.defect);
                    checked += 1;
                }
                screened[*i] = vec![[0.0; 4]; frame.len()];
            }
            for (i, seed, _) in &frames {
                assert_eq!(*seed, screening_seed(4, step, *i, ScreeningStage::OnBoard));
            }
            env.finish_step(&screened).unwrap();
        }
        assert!(checked > 0, "no image taken");
    }
}
