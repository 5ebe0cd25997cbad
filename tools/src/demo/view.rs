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
        let (columns, rows) = crossterm::terminal::size().unwrap_or((80, 24));
        let header = vec![
            format!("softmesh demo  {}", progress_bar(t, self.duration_s)),
            String::new(),
        ];
        let footer = vec![
            format!(
                "so far: position RMSE {}   size error {}   class {}   contact location {}",
                fmt_mm(&accuracy.position),
                fmt_percent(accuracy.size.mean_abs()),
                fmt_proportion(&accuracy.class),
                fmt_proportion(&accuracy.grasp.contact_location),
            ),
            "(Ctrl-C ends the demo early and prints the summary)".to_owned(),
        ];
        let screen = fit_screen(&header, &self.body_lines(), &footer, columns, rows);
        let mut stdout = std::io::stdout().lock();
        let _ = crossterm::queue!(
            stdout,
            crossterm::cursor::MoveTo(0, 0),
            crossterm::terminal::Clear(crossterm::terminal::ClearType::All)
        );
        // Raw lines: a terminal's own newline does not return the carriage
        // when output post-processing is off.
        let _ = stdout.write_all(screen.join("\r\n").as_bytes());
        let _ = stdout.flush();
    }

    /// The estimate and truth of every device, a blank line between groups.
    fn body_lines(&self) -> Vec<String> {
        let mut body = Vec::new();
        for joint in ["j1", "j2"] {
            let est = |kind| self.line(joint, kind, false);
            let truth = |kind| self.line(joint, kind, true);
            body.push(format!("{joint} pose    est   {}", est(FusedKind::Pose)));
            body.push(format!("            truth {}", truth(FusedKind::Pose)));
            body.push(format!("   wrench   est   {}", est(FusedKind::Wrench)));
            body.push(format!("            truth {}", truth(FusedKind::Wrench)));
        }
        body.push(format!(
            "arm chain   est   {}",
            self.line("arm", FusedKind::Chain, false)
        ));
        body.push(format!(
            "            truth {}",
            self.line("arm", FusedKind::Chain, true)
        ));
        body.push(String::new());
        for finger in ["gripper.finger_a", "gripper.finger_b"] {
            body.push(format!(
                "{finger:<17} est   {}",
                self.line(finger, FusedKind::Contact, false)
            ));
            body.push(format!(
                "{:<17} truth {}",
                "",
                self.line(finger, FusedKind::Contact, true)
            ));
        }
        body.push(format!(
            "gripper grasp     est   {}",
            self.line("gripper", FusedKind::Grasp, false)
        ));
        body.push(format!(
            "                  truth {}",
            self.line("gripper", FusedKind::Grasp, true)
        ));
        body
    }

    /// Leaves the terminal ready for the summary.
    pub fn finish(&mut self) {
        if self.live {
            println!();
        }
    }
}

/// The screen for a terminal of `columns` × `rows`: the header and footer
/// always (the progress and the figures so far), as much of the body as
/// fits below the header (blank lines go first, then the last rows, with a
/// line saying how many are hidden), every line cut to the width.
fn fit_screen(
    header: &[String],
    body: &[String],
    footer: &[String],
    columns: u16,
    rows: u16,
) -> Vec<String> {
    let room = usize::from(rows)
        .saturating_sub(header.len() + footer.len())
        // The cursor rests after the last line: keep it on the screen.
        .saturating_sub(1);
    let mut shown: Vec<&String> = body.iter().collect();
    if shown.len() > room {
        shown.retain(|line| !line.is_empty());
    }
    let hidden = shown.len().saturating_sub(room);
    let mut lines: Vec<String> = header.to_vec();
    if hidden > 0 {
        let kept = room.saturating_sub(1);
        lines.extend(shown[..kept].iter().map(|l| (*l).clone()));
        if room > 0 {
            lines.push(format!(
                "({} more rows: a terminal of {} rows shows them all)",
                shown.len() - kept,
                usize::from(rows) + shown.len() - kept - 1
            ));
        }
    } else {
        lines.extend(shown.iter().map(|l| (*l).clone()));
    }
    lines.extend(footer.iter().cloned());
    lines
        .into_iter()
        .map(|line| cut_to_width(&line, usize::from(columns)))
        .collect()
}

/// `line` in at most `width` characters, `…` ending a cut one.
fn cut_to_width(line: &str, width: usize) -> String {
    if line.chars().count() <= width {
        return line.to_owned();
    }
    let mut cut: String = line.chars().take(width.saturating_sub(1)).collect();
    if width > 0 {
        cut.push('…');
    }
    cut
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

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(prefix: &str, n: usize) -> Vec<String> {
        (0..n).map(|i| format!("{prefix} {i}")).collect()
    }

    #[test]
    fn an_80_by_24_terminal_keeps_the_progress_and_the_figures_on_screen() {
        let view = LiveView::new(true, 30.0);
        let header = vec!["progress".to_owned(), String::new()];
        let footer = vec![
            "so far: ".to_owned() + &"x".repeat(200),
            "ctrl-c".to_owned(),
        ];
        let screen = fit_screen(&header, &view.body_lines(), &footer, 80, 24);
        assert!(
            screen.len() < 24,
            "{} lines scroll the screen",
            screen.len()
        );
        assert_eq!(screen[0], "progress");
        assert!(screen[screen.len() - 2].starts_with("so far: "));
        assert_eq!(screen[screen.len() - 1], "ctrl-c");
        assert!(
            screen.iter().all(|l| l.chars().count() <= 80),
            "{screen:#?}"
        );
        assert!(screen[screen.len() - 2].ends_with('…'));
    }

    #[test]
    fn a_short_terminal_hides_the_last_rows_and_says_so() {
        let header = lines("h", 2);
        let footer = lines("f", 2);
        let mut body = lines("b", 6);
        body.insert(3, String::new());
        let screen = fit_screen(&header, &body, &footer, 80, 10);
        assert_eq!(screen.len(), 9, "{screen:#?}");
        assert_eq!(&screen[2..6], &lines("b", 4)[..]);
        assert!(screen[6].starts_with("(2 more rows"), "{screen:#?}");
        assert_eq!(&screen[7..], &footer[..]);
        let tall = fit_screen(&header, &body, &footer, 80, 40);
        assert_eq!(tall.len(), 2 + 7 + 2, "everything, blank line kept");
    }

    #[test]
    fn lines_are_cut_by_characters_not_bytes() {
        assert_eq!(cut_to_width("F_z 1.0 N·mm", 9), "F_z 1.0 …");
        assert_eq!(cut_to_width("short", 9), "short");
        assert_eq!(cut_to_width("anything", 0), "");
    }
}
