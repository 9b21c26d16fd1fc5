"""The parameters of ``apf`` and ``apfcc``: each with its default, JSON Schema and what it
trades off (``apfcc2d planners`` lists them)."""

from __future__ import annotations

from apfcc2d.planners.contract import Param
from apfcc2d.planners.steer_params import STEER_PARAMS

_NUM = {"type": "number"}
_POS = {"type": "number", "exclusiveMinimum": 0}
_NONNEG = {"type": "number", "minimum": 0}

APF_PARAMS: dict[str, Param] = {
    "k": Param(0.5, _NONNEG, "attraction gain (eq. 3, 5)"),
    "eta": Param(1.0, _NONNEG, "repulsion gain (eq. 4)"),
    "d_att": Param(10.0, _POS, "distance to the goal beyond which attraction stops growing"),
    "d_rep": Param(10.0, _POS, "repulsion threshold: no push from bodies farther than this"),
    "repulsion": Param(
        "surface",
        {"enum": ["center", "surface"]},
        "rho measured from the obstacle centre (the paper's literal reading) or between surfaces",
    ),
    "sensing_range": Param(
        None,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "surface gap within which other bodies are seen at all (null: d_rep)",
    ),
    "eps": Param(1e-3, _POS, "floor of rho, so that eq. (4) stays finite at contact"),
    "max_neighbors": Param(
        None,
        {"type": ["integer", "null"], "minimum": 1},
        "see at most this many nearest bodies (as ORCA's max_neighbors; null: all within "
        "sensing range)",
    ),
    "goal_fade": Param(
        2.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "within this distance d_f of its own goal, repulsion loses its part that points away "
        "from the goal and the rest is capped at |F_att| / (1 - d/d_f), so a goal beside "
        "parked neighbours stays reachable and stable (null: off)",
    ),
    "walls": Param(True, {"type": "boolean"}, "the world's bounds repel like bodies do"),
}

# APF-CC's cone force against the union of the cones (``escape: "union"``, the default; see
# ``escape``). Defaults chosen on CrowdNav's circle crossing (docs/crowdnav.md) and held
# against hold-out crowds, the scenario suite and the failure-mode tests; the paper worlds
# pin ``escape: "per_cone"`` and the paper's gains.
UNION_PARAMS: dict[str, Param] = {
    "escape": Param("union", {"enum": ["union", "per_cone"]},
                    "F_CC against the union of all cones (a velocity chosen from candidates) "
                    "or per cone, mu times each cone's tangent normal (the paper's eq. 6)"),
    "horizon": Param(8.0, _POS, "union: cones entered later than this (s) cost nothing; "
                     "longer is safer in crowds but turns earlier"),
    "horizon_walls": Param(0.5, {"type": ["number", "null"], "exclusiveMinimum": 0},
                           "union: the horizon for the world's bounds: they stand and are "
                           "known exactly, so only a contact within this many seconds "
                           "costs, and agents may use a narrow corridor's whole width "
                           "(null: horizon_standing)"),
    "horizon_standing": Param(2.0, {"type": ["number", "null"], "exclusiveMinimum": 0},
                              "union: the horizon for standing bodies (as ORCA's "
                              "time_horizon_obst): one can still steer round a parked body "
                              "later, and a long horizon freezes the agent before it "
                              "(null: horizon)"),
    "w_ttc": Param(5.0, _NONNEG, "union: weight (m/s * s) of the urgency 1/ttc - "
                   "1/horizon against the distance from the APF command; larger is safer "
                   "but strays further from the field"),
    "w_partner": Param(0.2, _NONNEG, "union: share of w_ttc for the urgency of a partner "
                       "that plans too (``reciprocal``): it does half of the avoidance and "
                       "the step guard keeps both to their half of the gap, so the agent "
                       "need not flee its cone early (a blind person keeps the whole "
                       "w_ttc); 1: every body alike"),
    "lateral": Param(0.5, _NONNEG, "union: weight of the part of c - v_apf across v_apf's "
                     "direction (the part along it counts whole): turning by an angle a "
                     "gives up only 1 - cos a of the progress, braking all that it takes "
                     "off; 1: |c - v_apf|, which makes a 30 degree turn cost as much as "
                     "halving the speed"),
    "commit": Param(2.0, _NONNEG, "union: a hysteresis on the side of passing: with u the "
                    "goal's direction and v the agent's own velocity, a candidate lying "
                    "further than v_apf toward the other side of u than v pays commit * that "
                    "distance * |sin(u, v)| (a turn under about 1 degree is on no side), so of "
                    "two near-equal ways out, left and right of a body (a door jamb, an agent "
                    "met head-on), the one it already turned to wins and it does not swap "
                    "sides every step; v_apf never pays, so away from every cone nothing "
                    "changes; 0: off"),
    "commit_person": Param(
        0.5, {"type": ["number", "null"], "minimum": 0},
        "union: ``commit`` for an agent that a walking body that does not plan threatens "
        "(v_apf enters its cone within the horizon, or touches it this step, or stands in "
        "its path ahead with ``lane``): a person blind to the agent does not keep to a side "
        "as a partner (``reciprocal``) does, so a side held against it stays right only as "
        "long as its own course does, and the agent must be free to swap sooner; against "
        "partners and bodies that stand (walls, shapes, parked bodies) the whole "
        "``commit`` holds (with 2 against people too, CrowdNav's noisy robot collided in 11 "
        "of 500 cases, 7 with 0.5); null: ``commit`` for every body"),
    "ttc_aggregate": Param("sum", {"enum": ["min", "sum"]},
                           "union: a candidate's urgency summed over every cone it enters "
                           "(crowded directions cost more) or from its earliest cone alone"),
    "ttc_aggregate_partner": Param(
        "sum", {"enum": ["max", "sum"]},
        "union, with ttc_aggregate sum: how the urgencies of partners that plan too "
        "(``reciprocal``) combine: summed like the other bodies', or only the most "
        "urgent partner's, added to the other bodies' sum. max (opt-in) trusts each "
        "partner to do its half of the avoidance, so eight partners' cones over one "
        "direction do not cost eight times; with exact sensing it lets crowds turn "
        "where summed urgencies brake (navground's Antipodal, Corridor), but with noisy "
        "sensing the partners' estimated velocities break that trust and dense rings "
        "touch (circle_32 in tools/seed_robustness.py --sensing noisy). People blind to "
        "the robot always keep the sum: crowded directions cost more"),
    "margin_growth": Param(0.1, _NONNEG, "union: m/s by which a moving body's enlarged disc "
                           "grows per second of look-ahead (it may change its velocity)"),
    "spread_growth": Param(
        1.0, _NONNEG,
        "union, under sensing with estimated velocities: a moving body that does not plan "
        "(an obstacle, a person, an agent that cannot see this one; not a partner, not a "
        "parked body) grows its disc by this many standard deviations of its estimated "
        "velocity (``body_vspread``) per second of look-ahead, on top of ``margin_growth``: "
        "the cones extrapolate an estimate, and the body may move as far off it as its "
        "spread says (CrowdNav's noisy robot: 7 collisions of 500 became 1, "
        "docs/crowdnav.md). 0: off; exact sensing has no spread"),
    "spread_growth_max": Param(
        0.25, _NONNEG,
        "union: the most (m/s) that ``spread_growth`` adds: a track seen once or twice has "
        "its prior's 2 m/s spread, and a disc growing that fast boxes the robot in (a "
        "person newly seen at a blind corner)"),
    "margin_growth_partner": Param(
        None, {"type": ["number", "null"], "minimum": 0},
        "union: ``margin_growth`` for a partner that plans too (``reciprocal``), whose change "
        "of course is the half of the avoidance it shares (the step guard keeps both to "
        "their half of the gap whatever it does). 0 lifts navground's Corridor, where "
        "oncoming agents' discs grown over the 8 s horizon fill the 3 m width, but 32 agents "
        "swapping across an exactly symmetric circle then meet packed at the centre and "
        "stay there; null: margin_growth"),
    "partner_growth_fade": Param(
        True, {"type": "boolean"},
        "union: a partner's disc (``reciprocal``) grows only as its present course needs: "
        "with miss the closest approach of the pair's relative velocity, reached at t, it "
        "grows fully for miss <= R (a collision course: which way the partner turns is "
        "unknown), not at all for miss >= R + the growth until min(t, horizon) (the course "
        "passes clear of the grown disc: a partner sharing the avoidance does not turn "
        "toward an agent it already passes), linearly between, and not for a partner not "
        "closing in; all of that only as far as the partner is under way (its speed over the "
        "agent's top speed, at most 1): one held up, crawling or standing in a jam, may move "
        "any way as soon as it can, and its disc grows whole (without that, waiting in a "
        "packed jam cost nothing and RVO2's Circle-250 stood for good). "
        "In navground's 3 m Corridor the oncoming lanes' grown discs then no longer fill "
        "the width; false: every partner's disc grows"),
    "partner_side": Param(
        0.3, _NONNEG,
        "union: a side convention among partners (``reciprocal``): m/s by which a "
        "partner's velocity-obstacle apex moves along the left normal of the line to it, so "
        "the relative motion is predicted to lean to the agent's right and passing on the "
        "right costs less than on the left. The partner adds the opposite vector, so both "
        "predict the same motion (as RVO's and navground's HL agents in effect keep right): "
        "oncoming lanes form and a ring turns one way rather than jamming. Whole for a pair "
        "meeting head-on (times cos^2 of the angle between the relative velocity and the "
        "line to the partner) and fading as contact nears (``partner_side_time``); people "
        "blind to the robot are not partners and are left alone; 0: off"),
    "partner_side_time": Param(
        2.0, _POS,
        "union: seconds to the partner's disc (at the present closing speed) under which "
        "``partner_side``'s lean fades linearly to 0: the side is chosen early, and near "
        "contact the prediction is the plain one (with the lean kept whole to contact, "
        "noisy sensing touched)"),
    "partner_side_keep": Param(
        True, {"type": "boolean"},
        "union: ``partner_side`` keeps the side a pass has already taken: with m the "
        "signed miss of the pair's present course (positive on the lean's side), the lean "
        "is scaled by clip(1 + m / R, -1, 1), R the enlarged radius, so it is whole for a "
        "course through the partner or already on its side, 0 for one passing R the other "
        "way, and reversed beyond 2 R: a convention does not fight a pass both have "
        "already begun the other way. With estimated velocities (``sensing``) m counts "
        "only beyond 2 D sigma_v / |w0| (D the distance, sigma_v the partner's velocity "
        "spread, w0 the relative velocity), the miss its spread leaves in doubt: a side "
        "read from noise would flip with it. False: the lean is the same whatever the "
        "course"),
    "partner_room": Param(
        0.5, {"type": ["number", "null"], "minimum": 0},
        "union: a partner (``reciprocal``) pinned to the bounds is not shared with: when its "
        "room to them along the way it would avoid to (its side of the pass, as "
        "``partner_side`` and ``partner_side_keep`` set it) is under this fraction of R, "
        "the enlarged radius, it cannot take its half of the pair's avoidance (RVO's "
        "half: R / 2 across a head-on meeting, hence 0.5), and the agent avoids it as a "
        "body of known velocity, taking the whole (its urgency still a partner's, "
        "``w_partner``: it plans, and moves where it can; at full weight, noisy sensing "
        "drove agents into the walls). In navground's Corridor agents against "
        "a wall backed away from an oncoming partner at the wall, each expecting the other "
        "to take half; null: every partner shares"),
    "headings": Param(32, {"type": "integer", "minimum": 4, "maximum": 720},
                      "union: candidate headings, evenly spread from the APF command's; more "
                      "is finer but slower"),
    "heading_warp": Param(1.25, {"type": "number", "minimum": 1},
                          "union: the headings' spacing within 90 degrees of the APF "
                          "command's direction: step k < q = headings / 4 turns by "
                          "90 (k / q) ** heading_warp degrees, so they lie finer near it "
                          "(at 32 headings and 1.25: 6.7, 15.9, 26.4, ...; 11.25 evenly), "
                          "where deviations are small and a way out just past a body's cone "
                          "is chosen; beyond 90 degrees they stay even. Only for a "
                          "holonomic agent under way that a walking body of told velocity "
                          "threatens (``numpy_path.warped``: with partners, estimated "
                          "velocities and steered robots the warp touched). CrowdNav++'s "
                          "250 cases: 16.04 s to 15.83 s, no collision; 1: evenly spread"),
    "goal_first": Param(2.0, {"type": ["number", "null"], "minimum": 0},
                        "union: seconds; a candidate whose straight path covers the goal "
                        "(passes it within the agent's radius) within this time ends "
                        "there, so a walking body's cone that it would enter only after "
                        "that is no threat to it (the agent has arrived); only for people "
                        "(``body_person``: not partners, carts or bouncing obstacles, "
                        "whose courses are not a person's walk), only while the agent is "
                        "not yet on its goal, and only this soon: a crawl that reaches "
                        "the goal late trusts a person's course too far "
                        "(``social_entering_elevator`` seeds 1 and 3 crept into the door "
                        "and took 3 s longer without the limit). CrowdNav++'s 250 cases: "
                        "15.72 s to 15.28 s, no more collisions (the robot braked for "
                        "people crossing behind its goal); null: off"),
    "speeds": Param(5, {"type": "integer", "minimum": 1, "maximum": 100},
                    "union: candidate speeds max_speed * l / speeds, l = 1..speeds (and 0)"),
    "reciprocal": Param(True, {"type": "boolean"}, "union: share the avoidance half and "
                        "half with bodies that plan too (other agents), as RVO does"),
    "predict": Param("constant_velocity", {"enum": ["constant_velocity", "standing"]},
                     "union: bodies move on with their current velocity, or stand"),
    "arrive": Param(0.5, {"type": ["number", "null"], "exclusiveMinimum": 0},
                    "union: attraction is max_speed toward the goal, ramping to 0 only "
                    "within this many metres (null: eq. 5's -k (q - q_g), which crawls)"),
    "rep_closing_only": Param(True, {"type": "boolean"}, "union: repulsion only from bodies "
                              "the agent closes in on (one passing by does not deflect it); "
                              "a partner's push times the cosine between their relative "
                              "velocity and the line to it, so it fades as a pass begins "
                              "rather than switching off and on every step"),
    "step_guard": Param(True, {"type": "boolean"}, "union: never a candidate that touches a "
                        "body within the next planner period"),
    "guard_reciprocal": Param(
        "half_gap", {"enum": ["half_gap", "predicted"]},
        "union: the step guard against a partner that plans too. half_gap: the agent closes "
        "in on it by at most half the surface gap per period (c . d_hat dt <= gap / 2), "
        "whatever the partner's own choice; two agents that both keep to their half cannot "
        "touch within the step (the line between the halves separates them), at any dt, and "
        "standing still always qualifies; the price is that a follower closes a gap by at "
        "most half per period (a stream keeps about max_speed * dt between surfaces). "
        "predicted: the partner is predicted to do its half of the avoidance at constant "
        "velocity, which at coarse periods lets both close the whole gap and touch"),
    "lead": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                  "union: seconds of a walking person's path ahead that also count as "
                  "occupied (discs along q + v s, s up to lead, moving with it): the agent "
                  "keeps out of where people will be, not only of where they are (CrowdNav++'s "
                  "intrusion zone looks 1.25 s ahead); null: off"),
    "lead_discs": Param(4, {"type": "integer", "minimum": 1, "maximum": 32},
                        "union: discs along each person's path ahead (``lead``)"),
    "lead_radius": Param(0.3, _POS, "union: radius (m) of the ``lead`` discs (CrowdNav++'s "
                         "0.3 m intrusion radius)"),
    "lane": Param(None, {"type": ["number", "null"], "exclusiveMinimum": 0},
                  "union: seconds of a walking person's path ahead (from it to q + v lane) "
                  "that a candidate pays for standing in (``escape.lanes``): CrowdNav++'s "
                  "intrusion zone looks 1.25 s ahead, e.g. 1.25; only bodies that do not plan and "
                  "walk (people), never partners; null (the default): off"),
    "w_lane": Param(0.75, _NONNEG, "union, with ``lane``: the cost (m/s, the deviation's "
                    "scale) per second that a candidate keeps the agent in one person's path "
                    "ahead within ``lane_horizon``: a bounded cost, so it chooses between "
                    "ways out and forbids none"),
    "lane_horizon": Param(2.0, _POS, "union, with ``lane``: seconds over which a candidate's "
                          "time in the persons' paths ahead is counted"),
    "lane_radius": Param(0.3, _NONNEG, "union, with ``lane``: added to the agent's radius, "
                         "the distance (m, centre to the path) that counts as in a person's "
                         "path (CrowdNav++'s 0.3 m)"),
    "group_gap": Param(1.5, _NONNEG, "union: people standing closer than this (m, surface "
                       "to surface) to each other stand together, and an agent goes round "
                       "the group rather than through it (``escape.groups``); 0: off"),
    "group_speed": Param(0.5, _NONNEG, "union, with ``group_gap``: people slower than this "
                         "(m/s) stand in their group (a member steps aside to let others by; "
                         "walking is faster)"),
    "sweep": Param(2.0, {"type": ["number", "null"], "exclusiveMinimum": 0},
                   "union: seconds of a turning shape's corner sweep that count as "
                   "occupied (its corners turned about the centre of rotation, kept clear "
                   "as standing discs): a turning shape's corners are faster than its "
                   "centre and than its nearest point; null: off (the nearest point alone)"),
    "sweep_discs": Param(8, {"type": "integer", "minimum": 1, "maximum": 64},
                         "union: discs along each corner's sweep (``sweep``)"),
    "rollout_step": Param(
        None, {"type": ["number", "null"], "exclusiveMinimum": 0},
        "union, steered robots (a ``kinematics`` other than holonomic): seconds between the "
        "samples of each candidate's rollout after its first planner period. Each candidate "
        "velocity is driven as the robot can (turning toward it at its turn limit while its "
        "speed ramps at max_acceleration; also backwards if it may ``reverse``) for "
        "``horizon`` seconds, and scored by its time to collision along that trajectory "
        "(the dynamic window approach); the robot commands the best one's first step when "
        "its APF command, so driven, is threatened (0.5 is the value measured in issue 27). "
        "null (the default, until the scenario suite holds with it: warehouse gets contacts "
        "under unicycles): candidates scored as straight velocities, as a holonomic agent's"),
    "threat_only": Param(True, {"type": "boolean"}, "union: score candidates only for agents "
                         "whose APF command is in a cone (exact: the others keep it)"),
    "block": Param(4096, {"type": ["integer", "null"], "minimum": 1},
                   "union: pairs scored per memory block (the same result; null: one block)"),
}


APFCC_PARAMS: dict[str, Param] = {
    **APF_PARAMS,
    "eta": Param(0.01, _NONNEG, "repulsion gain (eq. 4); in velocity units, 1 m/s at a gap of "
                 "about 0.15 m: the cones anticipate, repulsion only keeps clearance (the "
                 "paper's 1.0 lets repulsion, not the goal, choose the path near people)"),
    "d_rep": Param(0.5, _POS, "repulsion threshold (m): no push from bodies farther than this "
                   "(the paper: 10)"),
    "sensing_range": Param(6.0, {"type": ["number", "null"], "exclusiveMinimum": 0},
                           "surface gap within which other bodies are seen at all (null: "
                           "d_rep)"),
    "mu": Param(1.0, _NONNEG, "cone force gain (eq. 6)"),
    "margin": Param(0.1, _NONNEG, "added to agent + obstacle radius to make the cone radius R; "
                    "small, since the union's cones are predicted velocity obstacles"),
    "ttc_horizon": Param(
        4.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "ignore cones whose collision is further ahead than this many seconds; the force fades "
        "in over the last quarter of it (null: no limit)",
    ),
    "cone_velocity": Param(
        "apf",
        {"enum": ["apf", "velocity"]},
        "velocity tested against the cones: the APF command clipped to max speed, or the "
        "agent's own velocity (the APF command while it is at rest)",
    ),
    "goal_aware": Param(
        True,
        {"type": "boolean"},
        "ignore a standing body's cone when the goal comes before the collision",
    ),
    "urgency": Param(
        2.0,
        {"type": ["number", "null"], "exclusiveMinimum": 0},
        "seconds: a cone whose collision is closer than this pushes harder, mu * urgency / "
        "ttc (at most 10 mu); null: the paper's constant mu",
    ),
    "rim": Param(
        0.25,
        {"type": "number", "minimum": 0, "maximum": 1},
        "the cone force grows from 0 at the cone's rim to full over this fraction of the "
        "half-angle, so it does not flick on and off at the rim (0: the paper's hard rim)",
    ),
    "standing_speed": Param(
        0.2,
        _NONNEG,
        "a body slower than this counts as standing (a parked agent jiggles under force "
        "control)",
    ),
    **UNION_PARAMS,
    **STEER_PARAMS,
}
