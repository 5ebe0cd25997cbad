//! The simulated robot as a [`Source`] of the agent.
//!
//! The simulator's physics and stepping are sans-I/O ([`SimRobot::step`]
//! never waits and never reads a clock); the wall clock belongs to the
//! agent runtime, so the adapter that paces a [`SimRobot`] in real time
//! lives here: [`SimSource`] stamps simulated time 0 with the host clock
//! and sleeps until each step's simulated time has come.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::time::Instant;

use softmesh_codec::source::{Source, SourceError, SourceEvent, SourceInfo};
use softmesh_sim::scenario::Scenario;
use softmesh_sim::{SimError, SimOptions, SimRobot};

/// How the simulation keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// Each step waits until the wall clock reaches its simulated time.
    #[default]
    RealTime,
    /// Steps run back to back.
    AsFastAsPossible,
}

/// A [`SimRobot`] run as a [`Source`], paced by the wall clock.
#[derive(Debug)]
pub struct SimSource {
    robot: SimRobot,
    pacing: Pacing,
    /// The wall-clock instant of simulated time 0, set by the first step.
    wall_start: Option<Instant>,
    /// Stamp simulated time 0 with the host clock when the first step is
    /// due ([`SimSource::starting_now`]), not when the robot was made.
    start_when_due: bool,
}

impl SimSource {
    /// Runs `robot` with `pacing`.
    pub fn new(robot: SimRobot, pacing: Pacing) -> Self {
        Self {
            robot,
            pacing,
            wall_start: None,
            start_when_due: false,
        }
    }

    /// A robot running `scenario` whose simulated time 0 is now (the host
    /// clock, ns since the Unix epoch); in real time, when its first step
    /// is due, so that start-up before it (a Zenoh session opening, say)
    /// does not put every stamp that far behind the host's clock.
    pub fn starting_now(scenario: Scenario, pacing: Pacing) -> Result<Self, SimError> {
        let options = SimOptions {
            start_ns: system_time_ns(),
        };
        let mut source = Self::new(SimRobot::new(scenario, options)?, pacing);
        source.start_when_due = true;
        Ok(source)
    }

    /// The robot it runs.
    pub fn robot(&self) -> &SimRobot {
        &self.robot
    }

    /// Waits (real-time pacing) until the wall clock reaches sim time `t_s`.
    async fn pace(&mut self, t_s: f64) {
        if self.pacing != Pacing::RealTime {
            return;
        }
        let start = match self.wall_start {
            Some(start) => start,
            None => {
                if self.start_when_due {
                    let start_ns = system_time_ns().saturating_sub((t_s * 1e9).round() as u64);
                    self.robot.set_start_ns(start_ns);
                }
                *self.wall_start.insert(Instant::now())
            }
        };
        tokio::time::sleep_until(start + Duration::from_secs_f64(t_s)).await;
    }
}

impl SimSource {
    /// The scenario the robot runs.
    pub fn scenario(&self) -> &softmesh_sim::scenario::Scenario {
        self.robot.scenario()
    }
}

impl Source for SimSource {
    fn info(&self) -> SourceInfo {
        self.robot.info()
    }

    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        let Some(t_s) = self.robot.next_time_s() else {
            return Ok(false);
        };
        self.pace(t_s).await;
        Ok(self.robot.step(out)?)
    }
}

/// The host clock [ns since the Unix epoch].
fn system_time_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_sim::presets;

    const START_NS: u64 = 1_700_000_000_000_000_000;

    fn joint_robot(duration_s: f64) -> SimRobot {
        let mut scenario = presets::preset("joint").unwrap();
        scenario.duration_s = Some(duration_s);
        SimRobot::new(scenario, SimOptions { start_ns: START_NS }).unwrap()
    }

    #[tokio::test]
    async fn real_time_pacing_follows_the_wall_clock() {
        let mut source = SimSource::new(joint_robot(0.1), Pacing::RealTime);
        let started = std::time::Instant::now();
        let mut events = Vec::new();
        while source.next_events(&mut events).await.unwrap() {}
        assert!(started.elapsed() >= std::time::Duration::from_millis(95));
        let last = events.iter().rev().find_map(|e| match e {
            SourceEvent::Actuator { sample, .. } => Some(sample.stamp.timestamp_ns),
            _ => None,
        });
        assert!(last.unwrap() >= START_NS + 100_000_000);
    }

    #[tokio::test]
    async fn real_time_stamps_start_when_the_first_step_is_due_not_when_the_robot_was_made() {
        let mut scenario = presets::preset("joint").unwrap();
        scenario.duration_s = Some(0.02);
        let mut source = SimSource::starting_now(scenario, Pacing::RealTime).unwrap();
        // Start-up between making the robot and running it.
        tokio::time::sleep(std::time::Duration::from_millis(300)).await;
        let due = system_time_ns();
        let mut events = Vec::new();
        source.next_events(&mut events).await.unwrap();
        let first = events.iter().find_map(|e| match e {
            SourceEvent::Actuator { sample, .. } => Some(sample.stamp.timestamp_ns),
            _ => None,
        });
        let first = first.expect("an actuator sample at t = 0");
        assert!(
            first >= due && first - due < 200_000_000,
            "stamped {} ms from when it was due",
            (first as i64 - due as i64) / 1_000_000
        );
    }

    #[tokio::test]
    async fn unpaced_source_yields_exactly_the_robots_steps() {
        let mut robot = joint_robot(0.05);
        let mut stepped = Vec::new();
        while robot.step(&mut stepped).unwrap() {}
        let mut source = SimSource::new(joint_robot(0.05), Pacing::AsFastAsPossible);
        let mut sourced = Vec::new();
        while source.next_events(&mut sourced).await.unwrap() {}
        assert!(!stepped.is_empty());
        assert_eq!(sourced, stepped);
    }
}
