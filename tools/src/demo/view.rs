//! The demo's terminal: a live view of estimates against truth (or
//! progress lines when stdout is not a terminal), and the final summary.

use std::collections::BTreeMap;
use std::io::Write;
use std::time::Duration;

use softmesh_schema::codec::AnyMessage;
use softmesh_schema::{FusedKind, Mesh};

use super::accuracy::{Accuracy, ErrorSeries, Proportion};
use crate::render::describe;

/// What the terminal shows.
pub struct LiveView {
    live: bool,
    duration_s: f64,
    last_draw: Option<Duration>,
    latest: BTreeMap<(String, FusedKind, bool), AnyMessage>,
    pub undecodable: u64,
    messages: u64,
}

impl LiveView {
    pub fn new(live: bool, duration_s: f64) -> Self {
        Self {
            live,
            duration_s,
            last_draw: None,
            latest: BTreeMap::new(),
            undecodable: 0,
            messages: 0,
        }
    }

    /// Keeps the newest message of each stream.
    pub fn record(&mut self, device: &str, kind: FusedKind, truth: bool, message: AnyMessage) {
        self.messages += 1;
        self.latest
            .insert((device.to_owned(), kind, truth), message);
    }

    /// Redraws twice a second (live) or prints a progress line every 5 s.
    pub fn maybe_draw(&mut self, elapsed: Duration, accuracy: &Accuracy) {
        let period = if self.live {
            Duration::from_millis(500)
        } else {
            Duration::from_secs(5)
        };
        if self.last_draw.is_some_and(|t| elapsed < t + period) {
            return;
        }
        self.last_draw = Some(elapsed);
        let t = elapsed.as_secs_f64();
        if self.live {
            self.draw_screen(t, accuracy);
        } else {
            eprintln!(
                "{}  {} messages, position RMSE {}",
                progress_bar(t, self.duration_s),
                self.messages,
                accuracy
                    .position
                    .rmse()
                    .map(|r| format!("{:.2} mm", r * 1e3))
                    .unwrap_or_else(|| "-".into())
            );
        }
    }

    fn line(&self, device: &str, kind: FusedKind, truth: bool) -> String {
        self.latest
            .get(&(device.to_owned(), kind, truth))
            .map(describe)
            .unwrap_or_else(|| "(waiting)".into())
    }

    fn draw_screen(&self, t: f64, accuracy: &Accuracy) {
        let mut out = String::from("\x1b[H\x1b[2J");
        out += &format!("softmesh demo  {}\n\n", progress_bar(t, self.duration_s));
        for joint in ["j1", "j2"] {
            out += &format!(
                "{joint} pose    est   {}\n",
                self.line(joint, FusedKind::Pose, false)
            );
            out += &format!(
                "            truth {}\n",
                self.line(joint, FusedKind::Pose, true)
            );
            out += &format!(
                "   wrench   est   {}\n",
                self.line(joint, FusedKind::Wrench, false)
            );
            out += &format!(
                "            truth {}\n",
                self.line(joint, FusedKind::Wrench, true)
            );
        }
        out += &format!(
            "arm chain   est   {}\n",
            self.line("arm", FusedKind::Chain, false)
        );
        out += &format!(
            "            truth {}\n\n",
            self.line("arm", FusedKind::Chain, true)
        );
        for finger in ["gripper.finger_a", "gripper.finger_b"] {
            out += &format!(
                "{finger:<17} est   {}\n",
                self.line(finger, FusedKind::Contact, false)
            );
            out += &format!(
                "{:<17} truth {}\n",
                "",
                self.line(finger, FusedKind::Shape, true)
            );
        }
        out += &format!(
            "gripper grasp     est   {}\n",
            self.line("gripper", FusedKind::Grasp, false)
        );
        out += &format!(
            "                  truth {}\n\n",
            self.line("gripper", FusedKind::Grasp, true)
        );
        out += &format!(
            "so far: position RMSE {}   size error {}   class {}   contact location {}\n",
            fmt_mm(&accuracy.position),
            fmt_percent(accuracy.size.mean_abs()),
            fmt_proportion(&accuracy.class),
            fmt_proportion(&accuracy.grasp.contact_location),
        );
        out += "(Ctrl-C ends the demo early and prints the summary)\n";
        let mut stdout = std::io::stdout().lock();
        let _ = stdout.write_all(out.as_bytes());
        let _ = stdout.flush();
    }

    /// Leaves the terminal ready for the summary.
    pub fn finish(&mut self) {
        if self.live {
            println!();
        }
    }
}

fn progress_bar(t: f64, total: f64) -> String {
    const WIDTH: usize = 30;
    let fraction = (t / total).clamp(0.0, 1.0);
    let filled = (fraction * WIDTH as f64).round() as usize;
    format!(
        "[{}{}] {:5.1}/{:.0} s",
        "#".repeat(filled),
        ".".repeat(WIDTH - filled),
        t.min(total),
        total
    )
}

fn fmt_mm(series: &ErrorSeries) -> String {
    series
        .rmse()
        .map(|r| format!("{:.2} mm", r * 1e3))
        .unwrap_or_else(|| "-".into())
}

fn fmt_percent(value: Option<f64>) -> String {
    value
        .map(|v| format!("{:.1} %", v * 100.0))
        .unwrap_or_else(|| "-".into())
}

fn fmt_proportion(p: &Proportion) -> String {
    match (p.value(), p.wilson95()) {
        (Some(v), Some((lo, hi))) => format!(
            "{:.1} % ({}/{}, 95 % CI {:.1}–{:.1} %)",
            v * 100.0,
            p.successes,
            p.trials,
            lo * 100.0,
            hi * 100.0
        ),
        _ => "-".into(),
    }
}

/// Prints the accuracy summary (every figure measured in this run).
pub fn print_summary(
    heading: &str,
    accuracy: &Accuracy,
    mesh: &Mesh,
    elapsed_s: f64,
    interrupted: bool,
    json: bool,
) {
    let grasps = accuracy.grasp.class_over_grasps();
    if json {
        let summary = serde_json::json!({
            "site": mesh.site().as_str(),
            "domain": mesh.domain().map(|d| d.as_str()),
            "duration_s": elapsed_s,
            "interrupted": interrupted,
            "position_rmse_mm": accuracy.position.rmse().map(|r| r * 1e3),
            "position_rmse_percent_of_length": accuracy.position_percent_of_length(),
            "position_samples": accuracy.position.count,
            "chain_tip_rmse_mm": accuracy.chain_tip.rmse().map(|r| r * 1e3),
            "chain_joint_rmse_mm": accuracy.chain_joints.rmse().map(|r| r * 1e3),
            "fingertip_rmse_mm": accuracy.finger_tip.rmse().map(|r| r * 1e3),
            "force_z_nrmse": accuracy.force_z.nrmse(),
            "force_z_rmse_n": accuracy.force_z.rmse(),
            "torque_nrmse": accuracy.torque.nrmse(),
            "torque_rmse_nm": accuracy.torque.rmse(),
            "size_error_mean_abs_percent": accuracy.size.mean_abs().map(|v| v * 100.0),
            "size_error_mean_percent": accuracy.size.mean().map(|v| v * 100.0),
            "size_samples": accuracy.size.count,
            "class_accuracy": accuracy.class.value(),
            "class_wilson95": accuracy.class.wilson95(),
            "class_trials": accuracy.class.trials,
            "class_over_grasps_accuracy": grasps.value(),
            "class_over_grasps_wilson95": grasps.wilson95(),
            "class_over_grasps_trials": grasps.trials,
            "contact_location_accuracy": accuracy.grasp.contact_location.value(),
            "contact_location_wilson95": accuracy.grasp.contact_location.wilson95(),
            "contact_location_trials": accuracy.grasp.contact_location.trials,
            "contact_position_mean_abs_error_mm": accuracy.grasp.contact_position.mean_abs().map(|v| v * 1e3),
            "held_back_segment_accuracy": accuracy.grasp.held_back.value(),
            "held_back_segment_wilson95": accuracy.grasp.held_back.wilson95(),
            "held_back_segment_trials": accuracy.grasp.held_back.trials,
            "position_1sigma_coverage": accuracy.joint_coverage.position.value(),
            "force_z_1sigma_coverage": accuracy.joint_coverage.force_z.value(),
            "torque_1sigma_coverage": accuracy.joint_coverage.torque.value(),
            "estimates_not_ok": accuracy.not_ok,
            "estimates_unmatched": accuracy.unmatched,
        });
        println!("{summary}");
        return;
    }
    let nrmse = |s: &ErrorSeries| {
        s.nrmse()
            .map(|v| format!("{:.1} %", v * 100.0))
            .unwrap_or_else(|| "-".into())
    };
    println!(
        "{heading}: accuracy against the simulator's ground truth over {elapsed_s:.1} s{}",
        if interrupted { " (interrupted)" } else { "" }
    );
    println!(
        "  joint position RMSE     {}  ({} of joint length, {} estimates)",
        fmt_mm(&accuracy.position),
        accuracy
            .position_percent_of_length()
            .map(|p| format!("{p:.2} %"))
            .unwrap_or_else(|| "-".into()),
        accuracy.position.count
    );
    println!(
        "  manipulator tip RMSE    {}  ({} estimates)",
        fmt_mm(&accuracy.chain_tip),
        accuracy.chain_tip.count
    );
    println!(
        "  chain top plates RMSE   {}  ({} joint frames)",
        fmt_mm(&accuracy.chain_joints),
        accuracy.chain_joints.count
    );
    println!(
        "  fingertip RMSE          {}  ({} estimates)",
        fmt_mm(&accuracy.finger_tip),
        accuracy.finger_tip.count
    );
    println!(
        "  force F_z NRMSE         {}  (RMSE {})",
        nrmse(&accuracy.force_z),
        accuracy
            .force_z
            .rmse()
            .map(|r| format!("{r:.3} N"))
            .unwrap_or_else(|| "-".into())
    );
    println!(
        "  torque T_x, T_y NRMSE   {}  (RMSE {})",
        nrmse(&accuracy.torque),
        accuracy
            .torque
            .rmse()
            .map(|r| format!("{:.1} N·mm", r * 1e3))
            .unwrap_or_else(|| "-".into())
    );
    let coverage = &accuracy.joint_coverage;
    println!(
        "  1σ band holds           position {}, F_z {}, torque {} of errors (target 60–76 %)",
        super::joint_accuracy::percent(&coverage.position),
        super::joint_accuracy::percent(&coverage.force_z),
        super::joint_accuracy::percent(&coverage.torque),
    );
    println!(
        "  object size error       {} mean |error|, {} mean  ({} estimates)",
        fmt_percent(accuracy.size.mean_abs()),
        fmt_percent(accuracy.size.mean()),
        accuracy.size.count
    );
    println!("  shape class over grasps {}", fmt_proportion(&grasps));
    println!(
        "  shape class per sample  {}",
        fmt_proportion(&accuracy.class)
    );
    println!(
        "  contact location        {}  (segment per finger sample; position |error| {})",
        fmt_proportion(&accuracy.grasp.contact_location),
        accuracy
            .grasp
            .contact_position
            .mean_abs()
            .map(|v| format!("{:.1} mm", v * 1e3))
            .unwrap_or_else(|| "-".into())
    );
    println!(
        "  held-back segments      {}",
        fmt_proportion(&accuracy.grasp.held_back)
    );
    println!(
        "  ({} estimates flagged degraded/invalid, {} without truth nearby)",
        accuracy.not_ok, accuracy.unmatched
    );
}
