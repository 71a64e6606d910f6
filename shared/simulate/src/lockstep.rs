//! Many subjects in lockstep batches ([`run_subjects`]): the lockstep presets' subjects share
//! the baseline's element counts and substep plans, so a batch of them steps as one
//! ([`circulation::BatchSimulation`]: the element kernels over all lanes at once, each lane's
//! couplings its own). Each subject's result is bit-for-bit what [`crate::run_subject`] gives it
//! alone: its lane runs its own time steps, switches and recording, and nothing is chosen from
//! the batch.
//!
//! Two stages, each a batch of `lanes` lanes refilled as subjects leave it: the settling stage
//! (the settling phase's orders) and the recording stage (the preset's orders, the two recorded
//! beats). A subject leaves the first at its own change of mesh, which happens outside the batch
//! (a different structure), and waits for a lane of the second. A lane with no subject holds a
//! parked placeholder (the baseline at the same stage). A subject whose attempt fails leaves its
//! lane at once, with its own error, and is queued again at half its steps, as alone.

use std::collections::VecDeque;

use anatomy::{Subject, Tables};
use circulation::{BatchSimulation, LaneStatus, SegmentId, Simulation, MAX_LANES};

use crate::run::{lockstep_attempt, lockstep_substeps, switch, with_failures, BeatRun, RetryableError, Switch};
use crate::settings::{RunSettings, TimeStepping};
use crate::sites::SITES;
use crate::{run_subject, SubjectRun, SubjectRunError};

/// Runs every subject and returns their results in order. With a lockstep preset
/// ([`TimeStepping::Lockstep`]) they run in batches of `lanes` (1 … [`MAX_LANES`]; 4 fill one
/// AVX2 vector, 8 two), otherwise one after the other; either way each result is the one
/// [`run_subject`] gives. `progress(i, fraction)` reports subject i.
pub fn run_subjects(
    subjects: &[Subject],
    settings: &RunSettings,
    lanes: usize,
    progress: &mut dyn FnMut(usize, f64),
) -> Vec<Result<SubjectRun, SubjectRunError>> {
    let mut results: Vec<Option<Result<SubjectRun, SubjectRunError>>> = (0..subjects.len()).map(|_| None).collect();
    let mut ended = |i: usize, result| results[i] = Some(result);
    run_subjects_as_they_end(
        subjects,
        settings,
        lanes,
        SubjectEvents { wanted: &|_| true, progress, ended: &mut ended },
    );
    results.into_iter().map(|r| r.expect("every wanted subject ends with a result")).collect()
}

/// What [`run_subjects_as_they_end`] asks and tells of each subject (by its index in the slice).
pub struct SubjectEvents<'a> {
    /// Whether subject i is still wanted, asked before each network step of a batch (and each
    /// step of a subject going on alone after its batch): once not, the subject is dropped
    /// where it is (its lane freed, its retries not run) and ends without a result. The other
    /// lanes go on as before: a lane's numbers never depend on another's. A subject that runs
    /// whole by `run_subject` (a preset that does not step in lockstep, or a subject that does
    /// not fit the batch's structure, which never happens with the lockstep presets) is asked
    /// only before it starts.
    pub wanted: &'a dyn Fn(usize) -> bool,
    /// Subject i's progress, a fraction of its beats.
    pub progress: &'a mut dyn FnMut(usize, f64),
    /// Subject i's result, once, as soon as it has one (lanes end at their own times).
    pub ended: &'a mut dyn FnMut(usize, Result<SubjectRun, SubjectRunError>),
}

/// [`run_subjects`], each result handed over as soon as its subject ends, and subjects dropped
/// once no longer wanted: a farm worker's batch of jobs, each job with its own lease.
pub fn run_subjects_as_they_end(subjects: &[Subject], settings: &RunSettings, lanes: usize, events: SubjectEvents) {
    let SubjectEvents { wanted, progress, ended } = events;
    let TimeStepping::Lockstep { retries, .. } = settings.time_stepping else {
        for (i, subject) in subjects.iter().enumerate() {
            if wanted(i) {
                ended(i, run_subject(subject, settings, &mut |f| progress(i, f)));
            }
        }
        return;
    };
    let prepared = Tables::shared()
        .map_err(SubjectRunError::Tables)
        .and_then(|tables| Ok((tables, lockstep_substeps(tables, settings)?)));
    let (tables, substeps) = match prepared {
        Ok(prepared) => prepared,
        Err(error) => {
            for i in (0..subjects.len()).filter(|&i| wanted(i)) {
                ended(i, Err(error.clone()));
            }
            return;
        }
    };
    let mut farm = Lockstep {
        tables,
        settings,
        substeps,
        retries,
        subjects,
        tries: vec![Tries { scale: 1.0, failed: 0, first_failure: None }; subjects.len()],
        queue: (0..subjects.len()).collect(),
        ready: VecDeque::new(),
        lanes: lanes.clamp(1, MAX_LANES),
        wanted,
        ended,
    };
    farm.run(progress);
}

/// A subject's attempts so far: the scale of its steps, the failed runs and the first failure.
#[derive(Clone, Debug)]
struct Tries {
    scale: f64,
    failed: u32,
    first_failure: Option<String>,
}

/// A subject in a lane: its run through the beats and its attempt's plans.
struct Occupant {
    subject: usize,
    beats: BeatRun,
    plans: [circulation::TimeStepPlan; 3],
    element_steps_per_s: f64,
}

/// One stage's batch and who is in each lane.
struct Stage {
    batch: BatchSimulation,
    occupants: Vec<Option<Occupant>>,
    /// The recording stage (the preset's orders), or the settling one.
    recorded: bool,
}

struct Lockstep<'a> {
    tables: &'a Tables,
    settings: &'a RunSettings,
    substeps: [Vec<u32>; 2],
    retries: u32,
    subjects: &'a [Subject],
    tries: Vec<Tries>,
    /// Subjects waiting for a lane of the settling stage (a retry goes first).
    queue: VecDeque<usize>,
    /// Subjects whose settling is done, remeshed, waiting for a lane of the recording stage.
    ready: VecDeque<(Simulation, Occupant)>,
    lanes: usize,
    wanted: &'a dyn Fn(usize) -> bool,
    /// Hears each subject's result as soon as it has one.
    ended: &'a mut dyn FnMut(usize, Result<SubjectRun, SubjectRunError>),
}

impl Lockstep<'_> {
    fn run(&mut self, progress: &mut dyn FnMut(usize, f64)) {
        let (mut settling, mut recording) = match (self.stage(false), self.stage(true)) {
            (Ok(settling), Ok(recording)) => (settling, recording),
            // The baseline does not run at these settings (never for the shipped presets):
            // then each subject runs alone, and gets what it gets alone.
            _ => {
                for i in 0..self.subjects.len() {
                    self.alone(i, progress);
                }
                return;
            }
        };
        let probes: Vec<SegmentId> = {
            let network = recording.batch.lane(0).network();
            SITES.iter().filter_map(|site| network.segment_id(site.segment)).collect()
        };
        let busy = |stage: &Stage| stage.occupants.iter().any(Option::is_some);
        let full = |stage: &Stage| stage.occupants.iter().all(Option::is_some);
        loop {
            self.drop_unwanted(&mut settling);
            self.drop_unwanted(&mut recording);
            self.fill_settling(&mut settling, progress);
            self.fill_recording(&mut recording, progress);
            if !busy(&settling) && !busy(&recording) && self.queue.is_empty() && self.ready.is_empty() {
                break;
            }
            // A stage steps only with every lane taken: an empty lane would cost its share of
            // every step. One that is not full waits for subjects to come, or, where none can
            // come any more, its subjects go on alone (a lane taken out goes on exactly as in
            // the batch).
            if !full(&settling) && self.queue.is_empty() {
                self.drain(&mut settling, progress);
            }
            if !full(&recording) && self.queue.is_empty() && self.ready.is_empty() && !busy(&settling) {
                self.drain(&mut recording, progress);
            }
            if full(&settling) {
                self.advance(&mut settling, &probes, progress);
            }
            if full(&recording) {
                self.advance(&mut recording, &probes, progress);
            }
        }
    }

    /// Frees the lanes of subjects no longer wanted (parked, as a failed lane is) and drops
    /// them, and those waiting, without a result.
    fn drop_unwanted(&mut self, stage: &mut Stage) {
        for k in 0..self.lanes {
            if stage.occupants[k].as_ref().is_some_and(|occupant| !(self.wanted)(occupant.subject)) {
                stage.occupants[k] = None;
                stage.batch.park(k);
            }
        }
        let wanted = self.wanted;
        self.queue.retain(|&i| wanted(i));
        self.ready.retain(|(_, occupant)| wanted(occupant.subject));
    }

    /// Takes every subject out of a stage and runs it alone: to its change of mesh (then it
    /// waits for the recording stage), or to its end.
    fn drain(&mut self, stage: &mut Stage, progress: &mut dyn FnMut(usize, f64)) {
        for k in 0..self.lanes {
            let Some(occupant) = stage.occupants[k].take() else { continue };
            let Some(simulation) = self.take_out(stage, k, occupant.subject) else { continue };
            self.go_on_alone(simulation, occupant, progress);
        }
    }

    /// Subject i's simulation out of lane k, a parked placeholder in its place.
    fn take_out(&mut self, stage: &mut Stage, k: usize, i: usize) -> Option<Simulation> {
        let taken = self
            .placeholder(stage.recorded)
            .and_then(|placeholder| stage.batch.replace(k, placeholder).map_err(|(error, _)| error.to_string()));
        stage.batch.park(k);
        match taken {
            Ok(simulation) => Some(simulation),
            Err(message) => {
                self.fail(i, RetryableError::from(SubjectRunError::Settings(message)));
                None
            }
        }
    }

    /// A subject's run alone from where it is, as `run_beats` steps it: until a switch changes
    /// the mesh (it then waits for the recording stage) or to its end.
    fn go_on_alone(
        &mut self,
        mut simulation: Simulation,
        mut occupant: Occupant,
        progress: &mut dyn FnMut(usize, f64),
    ) {
        let i = occupant.subject;
        loop {
            if !(self.wanted)(i) {
                return;
            }
            if occupant.beats.is_done(simulation.time_s()) {
                return self.finished(&simulation, occupant, progress);
            }
            while let Some(change) = occupant.beats.due_switch(simulation.time_s(), simulation.time_step_s()) {
                if change.network.is_some() {
                    return self.settled(simulation, change, occupant);
                }
                simulation = match switch(simulation, &change) {
                    Ok(simulation) => simulation,
                    Err(error) => return self.retry(occupant, error),
                };
                occupant.beats.switched();
            }
            if let Err(error) = simulation.step() {
                return self.retry(occupant, error);
            }
            occupant.beats.stepped(&simulation, &mut |f| progress(i, f));
        }
    }

    /// A subject's result at its end.
    fn finished(&mut self, simulation: &Simulation, occupant: Occupant, progress: &mut dyn FnMut(usize, f64)) {
        let i = occupant.subject;
        let mut run = occupant.beats.finish(simulation, &mut |f| progress(i, f));
        run.element_steps_per_s = occupant.element_steps_per_s;
        let tries = &self.tries[i];
        let result = Ok(with_failures((run, tries.failed, tries.first_failure.clone())));
        (self.ended)(i, result);
    }

    /// A stage's batch with a parked placeholder in every lane.
    fn stage(&self, recorded: bool) -> Result<Stage, String> {
        let lanes = (0..self.lanes).map(|_| self.placeholder(recorded)).collect::<Result<Vec<_>, _>>()?;
        let mut batch = BatchSimulation::new(lanes).map_err(|e| e.to_string())?;
        for k in 0..self.lanes {
            batch.park(k);
        }
        Ok(Stage { batch, occupants: (0..self.lanes).map(|_| None).collect(), recorded })
    }

    /// The baseline at the start of the settling stage, or (`recorded`) remeshed for the
    /// recording stage: what holds a lane no subject is in.
    fn placeholder(&self, recorded: bool) -> Result<Simulation, String> {
        let attempt = lockstep_attempt(self.tables, &Subject::baseline(), self.settings, &self.substeps, 1.0)
            .map_err(|e| format!("the baseline: {e}"))?;
        if !recorded {
            return Ok(attempt.simulation);
        }
        let change = attempt.switches.first().ok_or("the baseline has no recorded phase")?;
        switch(attempt.simulation, change).map_err(|e| format!("the baseline's change of mesh: {e}"))
    }

    /// Puts waiting subjects into the settling stage's free lanes.
    fn fill_settling(&mut self, stage: &mut Stage, progress: &mut dyn FnMut(usize, f64)) {
        for k in 0..self.lanes {
            while stage.occupants[k].is_none() {
                let Some(i) = self.queue.pop_front() else { return };
                let subject = &self.subjects[i];
                let attempt =
                    match lockstep_attempt(self.tables, subject, self.settings, &self.substeps, self.tries[i].scale) {
                        Ok(attempt) => attempt,
                        Err(error) => {
                            self.fail(i, RetryableError::from(error));
                            continue;
                        }
                    };
                let beats = BeatRun::new(&attempt.simulation, subject, self.settings, attempt.switches);
                let occupant = Occupant {
                    subject: i,
                    beats,
                    plans: attempt.plans,
                    element_steps_per_s: attempt.element_steps_per_s,
                };
                match stage.batch.replace(k, attempt.simulation) {
                    Ok(_placeholder) => stage.occupants[k] = Some(occupant),
                    // Not of the batch's structure (never for the lockstep presets' subjects):
                    // it runs alone, with the same numbers.
                    Err(_) => self.alone(i, progress),
                }
            }
        }
    }

    /// Puts settled subjects into the recording stage's free lanes.
    fn fill_recording(&mut self, stage: &mut Stage, progress: &mut dyn FnMut(usize, f64)) {
        for k in 0..self.lanes {
            while stage.occupants[k].is_none() {
                let Some((simulation, occupant)) = self.ready.pop_front() else { return };
                let i = occupant.subject;
                match stage.batch.replace(k, simulation) {
                    Ok(_placeholder) => stage.occupants[k] = Some(occupant),
                    Err(_) => self.alone(i, progress),
                }
            }
        }
    }

    /// One network step of a stage: each lane's switches due (those that change the mesh take
    /// the subject out of the settling stage), the step, then each lane's recording, end or
    /// failure.
    fn advance(&mut self, stage: &mut Stage, probes: &[SegmentId], progress: &mut dyn FnMut(usize, f64)) {
        for k in 0..self.lanes {
            let Some(occupant) = stage.occupants[k].as_mut() else { continue };
            loop {
                let (time, step) = stage.batch.lane_clock(k);
                let Some(change) = occupant.beats.due_switch(time, step) else { break };
                if change.network.is_some() {
                    let occupant = stage.occupants[k].take().expect("occupied");
                    self.leave(stage, k, change, occupant);
                    break;
                }
                if let Err(error) = stage.batch.change_time_step(k, change.time_step_s, change.scheme) {
                    let occupant = stage.occupants[k].take().expect("occupied");
                    self.failed(stage, k, occupant, error);
                    break;
                }
                occupant.beats.switched();
            }
        }
        if !stage.batch.any_running() {
            return;
        }
        stage.batch.step();
        for k in 0..self.lanes {
            let Some(occupant) = stage.occupants[k].as_mut() else { continue };
            if let LaneStatus::Failed(error) = stage.batch.status(k).clone() {
                let occupant = stage.occupants[k].take().expect("occupied");
                self.failed(stage, k, occupant, error);
                continue;
            }
            let (time, _) = stage.batch.lane_clock(k);
            let i = occupant.subject;
            let segments = if occupant.beats.is_recording(time) { probes } else { &[] };
            occupant.beats.stepped(stage.batch.lane_with_segments(k, segments), &mut |f| progress(i, f));
            if occupant.beats.is_done(time) {
                let occupant = stage.occupants[k].take().expect("occupied");
                self.finished(stage.batch.lane(k), occupant, progress);
                stage.batch.park(k);
            }
        }
    }

    /// A subject leaves the settling stage at its change of mesh: its simulation is taken out
    /// (a placeholder parks in its lane), then switched.
    fn leave(&mut self, stage: &mut Stage, k: usize, change: Switch, occupant: Occupant) {
        if let Some(simulation) = self.take_out(stage, k, occupant.subject) {
            self.settled(simulation, change, occupant);
        }
    }

    /// A settled subject's change of mesh, then it waits for the recording stage.
    fn settled(&mut self, simulation: Simulation, change: Switch, mut occupant: Occupant) {
        let simulation = match switch(simulation, &change) {
            Ok(simulation) => simulation,
            Err(error) => return self.retry(occupant, error),
        };
        occupant.beats.switched();
        // A switch due right after (the last beat's, where the beat before the last is short)
        // is taken before the next step, in the recording stage or alone.
        self.ready.push_back((simulation, occupant));
    }

    /// The subject in lane k failed: the lane is freed (parked) and the subject retried.
    fn failed(&mut self, stage: &mut Stage, k: usize, occupant: Occupant, error: circulation::SimulationError) {
        stage.batch.park(k);
        self.retry(occupant, error);
    }

    fn retry(&mut self, occupant: Occupant, error: circulation::SimulationError) {
        let failure = SubjectRunError::Simulation(error).describe_steps(&occupant.plans);
        self.fail(occupant.subject, failure);
    }

    /// Subject i's attempt failed: queued again at half its steps where a smaller step may
    /// mend it and retries are left, else its error — as `with_retries` decides alone.
    fn fail(&mut self, i: usize, failure: RetryableError) {
        let tries = &mut self.tries[i];
        let RetryableError { error, retryable, context } = failure;
        if retryable && tries.failed < self.retries {
            tries.first_failure.get_or_insert_with(|| format!("{context}: {error}"));
            tries.scale *= 0.5;
            tries.failed += 1;
            self.queue.push_front(i);
        } else if context.is_empty() {
            (self.ended)(i, Err(error));
        } else {
            (self.ended)(i, Err(SubjectRunError::Retried { error: Box::new(error), runs: tries.failed + 1, context }));
        }
    }

    fn alone(&mut self, i: usize, progress: &mut dyn FnMut(usize, f64)) {
        if !(self.wanted)(i) {
            return;
        }
        let result = run_subject(&self.subjects[i], self.settings, &mut |f| progress(i, f));
        (self.ended)(i, result);
    }
}
