"""Every key of metrics.json with what it means: docs/outputs.md is written from these
(tools/gen_docs.py) and a test checks that a run's metrics.json has exactly these keys."""

from __future__ import annotations

DOCUMENT = {  # the top level
    "world": "the world's name",
    "source": "the world file run",
    "control": "`velocity` or `force`: what the planner's command is",
    "dt": "planner period (s)",
    "seed": "the world's seed",
    "substeps": "physics steps per dt",
    "planners": "the planner groups as run: type, parameters and the agents of each",
    "notes": "what the run chose for itself (e.g. substeps), one line each",
    "steps": "steps simulated",
    "t_end": "simulated time when the run ended (s)",
    "ended_by": "why it ended: `all_arrived`, `duration` or `interrupted`",
    "interrupted": "ended by SIGINT or SIGTERM (the files so far are complete)",
    "signal": "the signal that interrupted it (null: none)",
    "summary": "the world's numbers and each agent's (below)",
    "expect": "the world's expect block: `ok` and each check's key, wanted and got",
    "video": "the video written (file, frames, fps, codec, size), null without one",
    "wall": "wall-clock numbers, the only ones that differ between two runs: "
            "`wall_time_s`, `steps_per_s`",
    "pedestrian_wall_gap": "worlds with pedestrians among walls only: the smallest gap "
                           "between a pedestrian and a wall (m; negative: inside)",
}

SUMMARY = {  # summary: the world's numbers
    "agents_total": "how many agents the world has",
    "arrived": "how many agents reached their goal",
    "stuck": "agents not arrived that made no progress over the last stuck window",
    "timeout": "agents not arrived, still making progress at the end",
    "success": "every agent arrived and nothing ever touched (CrowdNav's success)",
    "all_arrived": "every agent reached its goal, contacts or not",
    "contacts": "contact begins between an agent and anything (pymunk)",
    "contacts_by_kind": "those contact begins by what the agent touched: `agent`, "
                        "`obstacle`, `wall`",
    "collision_free": "no contact in the whole run",
    "min_clearance": "the smallest surface gap of any agent to any body or shape within "
                     "its sensing range (m); null if none was ever in range",
    "time_all_arrived": "time the last agent arrived (s); null unless all arrived",
    "mean_time_to_goal": "mean arrival time of the agents that arrived (s)",
    "total_path_length": "summed path length of the agents up to their first arrival (m)",
    "discomfort_frequency": "share of agent-steps with a surface gap under 0.2 m "
                            "(CrowdNav's discomfort)",
    "crowdnav_collision_free": "no collision by CrowdNav's rule (no agent's straight-line "
                               "motion over a step comes closer than touching)",
    "E_total": "summed accumulated force E of the agents (the paper's eq. 9)",
    "social": "the run's social-navigation numbers (docs/social-metrics.md)",
    "agents": "one entry per agent (below)",
    "efficacy_mean": "mean over agent-steps up to arrival of the speed toward the target "
                     "over max_speed (navground's efficacy)",
    "safety_violation_time": "summed time agents spent with a body inside their safety margin "
                             "(the planner's `margin`; navground's safety violation) (s)",
    "max_safety_violation": "the deepest a body reached into an agent's safety margin (m)",
}

AGENT = {  # summary.agents[]: each agent's numbers
    "id": "the agent's id",
    "status": "`arrived`, `stuck` or `timeout`",
    "time_to_goal": "time of its first arrival (s); null if it never arrived",
    "path_length": "path length up to its first arrival (m)",
    "min_clearance": "its smallest surface gap to any body or shape within its sensing "
                     "range (m)",
    "contacts": "its contact begins (pymunk), parked or not",
    "E": "accumulated force E (the paper's eq. 8-9), up to its first arrival",
    "E_accel": "E's acceleration part, the sum of m |s_k - s_(k-1)|",
    "E_turn": "E's turning part, the sum of m (s_k + s_(k-1))/2 |theta_k - theta_(k-1)|",
    "final_goal_distance": "distance from its goal at the end (m)",
    "cone_steps": "steps in which its APF command lay in at least one collision cone",
    "inside_events": "body-steps it spent inside another body's enlarged disc (radius R "
                     "of the cone), summed over bodies",
    "discomfort_steps": "steps with a surface gap under 0.2 m, up to its arrival",
    "swept_collisions": "steps whose straight-line motion came closer than touching "
                        "(CrowdNav's collision rule)",
    "max_turn_rate": "largest |omega| of its heading (rad/s)",
    "curvature": "mean |d theta / ds| along its path (1/m)",
    "jerk_rms": "RMS jerk of its sampled positions (m/s^3)",
    "intimate_time": "time within 0.45 m of a person (s; HuNavSim)",
    "intimate_share": "that time's share of its steps",
    "personal_time": "time within 0.45-1.2 m of a person (s)",
    "personal_share": "that time's share of its steps",
    "social_time": "time within 1.2-3.6 m of a person (s)",
    "social_share": "that time's share of its steps",
    "intrusion_steps": "steps it intruded on a person's future path (CrowdNav++)",
    "intrusion_time_ratio": "intrusion steps over its steps (CrowdNav++'s ITR)",
    "social_distance": "mean distance to the intruded person during intrusions (m; "
                       "CrowdNav++'s SD)",
    "path_irregularity": "mean angle between heading and goal direction (rad; SocNavBench)",
    "path_efficiency": "straight-line distance over path length, if it arrived (SEAN)",
    "time_not_moving": "time it stood still before arriving (s; HuNavSim)",
    "deadlock_time": "time without progress for the stuck window while not arrived (s)",
    "deadlock": "it was ever deadlocked",
    "efficacy": "mean over its steps up to arrival of its speed toward the target over "
                "max_speed (navground's efficacy)",
    "safety_violation_time": "time it had a body inside its safety margin (s)",
    "max_safety_violation": "the deepest a body reached into its safety margin (m)",
}


TASK_SUMMARY = {  # summary, in worlds whose agents have a `task` only
    "legs": "targets the agents' tasks reached (task legs), all agents together",
    "leg_time_mean": "mean time of a leg, from leaving a target (or the start) to reaching "
                     "the next (s); null without legs",
}

TASK_AGENT = {  # summary.agents[], for an agent with a `task` only
    "legs": "waypoints or random task: targets reached",
    "leg_time_mean": "waypoints or random task: mean time of its legs (s)",
    "along": "direction task: the way gone along its direction (m)",
}
