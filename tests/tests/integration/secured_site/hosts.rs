//! Where the secured site's processes run: two of the project's own test
//! hosts (network namespaces) where they can be made, loopback otherwise.
//!
//! - `brain` runs the router and the fusion process; a veth pair joins it
//!   to this test's own network namespace (the probes, the observer and the
//!   Python viewer), and the router listens on its address on that link;
//! - `robot` runs the edge agent, on a second veth pair to `brain`, with a
//!   route to the router's address;
//! - a peer with scouting on is started beside the router, in `brain`.

use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use softmesh_tests::{ip, Proc};

/// The router's address on the test's link (brain side).
const ROUTER_ADDR: &str = "169.254.91.2";
const TEST_SIDE: &str = "169.254.91.1";
const ROBOT_ADDR: &str = "169.254.92.1";
const BRAIN_ROBOT_SIDE: &str = "169.254.92.2";

/// Two namespaces and the links above; removed on drop.
pub struct TestHosts {
    brain: String,
    robot: String,
    test_link: String,
}

/// Where the site runs.
pub enum Placement {
    Hosts(TestHosts),
    Loopback,
}

impl Placement {
    /// Test hosts if they can be made here, else loopback (saying why).
    pub fn create() -> Placement {
        match TestHosts::create() {
            Ok(hosts) => Placement::Hosts(hosts),
            Err(why) => {
                eprintln!(
                    "secured site on loopback: network namespaces cannot be made here ({why})"
                );
                Placement::Loopback
            }
        }
    }

    /// The address nodes reach the router by.
    pub fn router_address(&self) -> &'static str {
        match self {
            Placement::Hosts(_) => ROUTER_ADDR,
            Placement::Loopback => "127.0.0.1",
        }
    }

    /// Starts `program` on the brain host.
    pub fn spawn_on_brain(&self, name: &str, program: &Path, args: &[String]) -> Proc {
        match self {
            Placement::Hosts(h) => spawn_in(&h.brain, name, program, args),
            Placement::Loopback => Proc::spawn(name, program, args),
        }
    }

    /// Starts `program` on the robot host.
    pub fn spawn_on_robot(&self, name: &str, program: &Path, args: &[String]) -> Proc {
        match self {
            Placement::Hosts(h) => spawn_in(&h.robot, name, program, args),
            Placement::Loopback => Proc::spawn(name, program, args),
        }
    }
}

/// `ip netns exec <ns> <program> <args>` as a managed process.
fn spawn_in(ns: &str, name: &str, program: &Path, args: &[String]) -> Proc {
    let mut full = vec![
        "netns".to_owned(),
        "exec".to_owned(),
        ns.to_owned(),
        program.display().to_string(),
    ];
    full.extend(args.iter().cloned());
    Proc::spawn(name, Path::new("/usr/sbin/ip"), &full)
}

impl TestHosts {
    fn create() -> Result<Self, String> {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let tag = format!(
            "{}{}",
            std::process::id() % 10_000,
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        let hosts = TestHosts {
            brain: format!("smsb{tag}"),
            robot: format!("smsr{tag}"),
            test_link: format!("smst{tag}a"),
        };
        // The first namespace tells whether they can be made here at all.
        ip(&["netns", "add", &hosts.brain])?;
        let fail = |e: String| -> ! { panic!("making the test hosts failed: {e}") };
        let must = |args: &[&str]| ip(args).unwrap_or_else(|e| fail(e));
        must(&["netns", "add", &hosts.robot]);
        for ns in [&hosts.brain, &hosts.robot] {
            must(&["-n", ns, "link", "set", "lo", "up"]);
        }
        // This test's namespace <-> brain.
        let brain_side = format!("smst{tag}b");
        must(&[
            "link",
            "add",
            &hosts.test_link,
            "type",
            "veth",
            "peer",
            "name",
            &brain_side,
        ]);
        must(&["link", "set", &brain_side, "netns", &hosts.brain]);
        must(&[
            "addr",
            "add",
            &format!("{TEST_SIDE}/30"),
            "dev",
            &hosts.test_link,
        ]);
        must(&["link", "set", &hosts.test_link, "up"]);
        must(&[
            "-n",
            &hosts.brain,
            "addr",
            "add",
            &format!("{ROUTER_ADDR}/30"),
            "dev",
            &brain_side,
        ]);
        must(&["-n", &hosts.brain, "link", "set", &brain_side, "up"]);
        // robot <-> brain, and the robot's route to the router's address.
        let (robot_side, brain_robot) = (format!("smsr{tag}a"), format!("smsr{tag}b"));
        must(&[
            "link",
            "add",
            &robot_side,
            "type",
            "veth",
            "peer",
            "name",
            &brain_robot,
        ]);
        must(&["link", "set", &robot_side, "netns", &hosts.robot]);
        must(&["link", "set", &brain_robot, "netns", &hosts.brain]);
        must(&[
            "-n",
            &hosts.robot,
            "addr",
            "add",
            &format!("{ROBOT_ADDR}/30"),
            "dev",
            &robot_side,
        ]);
        must(&["-n", &hosts.robot, "link", "set", &robot_side, "up"]);
        must(&[
            "-n",
            &hosts.brain,
            "addr",
            "add",
            &format!("{BRAIN_ROBOT_SIDE}/30"),
            "dev",
            &brain_robot,
        ]);
        must(&["-n", &hosts.brain, "link", "set", &brain_robot, "up"]);
        must(&[
            "-n",
            &hosts.robot,
            "route",
            "add",
            &format!("{ROUTER_ADDR}/32"),
            "via",
            BRAIN_ROBOT_SIDE,
        ]);
        Ok(hosts)
    }
}

impl Drop for TestHosts {
    fn drop(&mut self) {
        let _ = ip(&["link", "del", &self.test_link]);
        let _ = ip(&["netns", "del", &self.robot]);
        let _ = ip(&["netns", "del", &self.brain]);
    }
}
