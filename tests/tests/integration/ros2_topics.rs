//! `[ros2]`: the simulated robot, the edge agent and the fusion process with
//! ROS 2 output on; a ROS 2 client written by others (PyPI
//! `zenoh-ros2-sdk`, rmw_zenoh's conventions in pure Python) subscribes to
//! a joint's PoseStamped and WrenchStamped, finds every topic in its graph
//! listing, and each message it receives equals the fused state queried
//! over plain Zenoh at that message's stamp (`tests/reference/ros2_client.py`).

use std::time::{Duration, Instant};

use serde_json::Value;
use softmesh_tests::{
    endpoint, free_port, python, spawn_fusion, spawn_sim_edge, temp_file, test_router, unique_site,
};

/// Messages of each type the client checks.
const MESSAGES: &str = "20";

fn fusion_config(site: &str, listen: &str, domain_id: u16) -> String {
    let devices = softmesh_tests::DEMO_ROBOT_DEVICES;
    format!(
        r#"
[zenoh]
connect = ["{listen}"]
[ros2]
enabled = true
domain_id = {domain_id}
[engine]
site = "{site}"
{devices}
"#
    )
}

#[test]
fn a_ros2_client_of_others_sees_the_topics_and_gets_the_fused_pose_and_wrench() {
    let site = unique_site("ros2");
    let port = free_port();
    // A ROS domain other than the default, to see it is the one used.
    let domain_id = 1 + port % 232;
    // The test's own session is the router every process connects to.
    let _router = test_router(port);
    let _edge = spawn_sim_edge("demo", &site, port);
    let config = temp_file(
        "fusion.toml",
        &fusion_config(&site, &endpoint(port), domain_id),
    );
    let _fusion = spawn_fusion(&config);

    // The client waits up to 60 s for its messages; a debug-built fusion
    // process needs a few seconds to connect and fuse, so a run that got
    // too few (exit 2) is tried again until the deadline.
    let deadline = Instant::now() + Duration::from_secs(240);
    let out = loop {
        let out = python(
            "ros2_client.py",
            &[
                &port.to_string(),
                &site,
                &domain_id.to_string(),
                "j1",
                MESSAGES,
            ],
        );
        if out.status.code() != Some(2) || Instant::now() >= deadline {
            break out;
        }
        std::thread::sleep(Duration::from_secs(1));
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "ros2_client.py:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let topics = lines[0]["topics"].as_array().expect("the graph listing");
    let types_of = |name: &str| -> Vec<String> {
        topics
            .iter()
            .find(|t| t[0] == name)
            .map(|t| {
                t[1].as_array()
                    .unwrap()
                    .iter()
                    .map(|s| s.as_str().unwrap().to_owned())
                    .collect()
            })
            .unwrap_or_else(|| panic!("{name} not in the ROS graph: {topics:?}"))
    };
    let ns = format!("/softmesh/{site}");
    for (topic, ros_type) in [
        (format!("{ns}/j1/pose"), "geometry_msgs/msg/PoseStamped"),
        (format!("{ns}/j2/wrench"), "geometry_msgs/msg/WrenchStamped"),
        (format!("{ns}/arm/tip"), "geometry_msgs/msg/PoseStamped"),
        ("/tf".to_owned(), "tf2_msgs/msg/TFMessage"),
        (
            format!("{ns}/gripper/finger_a/centreline"),
            "nav_msgs/msg/Path",
        ),
        (
            format!("{ns}/gripper/finger_b/contact"),
            "std_msgs/msg/Float64MultiArray",
        ),
        (
            format!("{ns}/gripper/grasp"),
            "std_msgs/msg/Float64MultiArray",
        ),
    ] {
        assert!(
            types_of(&topic).iter().any(|t| t == ros_type),
            "{topic}: {:?}",
            types_of(&topic)
        );
    }
    let checked: Vec<&Value> = lines[1..].iter().collect();
    let wanted: usize = MESSAGES.parse().unwrap();
    for leaf in ["pose", "wrench"] {
        let topic = format!("{ns}/j1/{leaf}");
        let of_topic: Vec<&&Value> = checked.iter().filter(|c| c["topic"] == topic).collect();
        assert_eq!(of_topic.len(), wanted, "{topic}: {stdout}");
        assert!(of_topic.iter().all(|c| c["ok"] == true), "{stdout}");
    }
}
