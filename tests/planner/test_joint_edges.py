"""arm_plan.planner.joint_edges: certified straight joint edges and the nodes' elbow rule, checked
by the test's own kinematics and distances."""

from __future__ import annotations

import math

import numpy as np

from arm_plan import Arm, Obstacle
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.planner.joint_edges import MIN_SINE, certify_edge, node_ok, same_branch
from chain_family import Chain, oracle_joint_positions, vector_clearances


def test_a_certified_edge_bound_is_below_the_dense_minimum(tmp_path):
    """Random 3- and 4-joint arms (base moved and turned, axes mixed), random discs, random edges:
    a clear edge's bound is at or below the oracle's minimum over 4001 samples and above the margin;
    a blocked edge's blocking sample is at or below the margin by the oracle."""
    rng = np.random.default_rng(20)
    clear = blocked = tight = 0
    for k in range(12):
        dof = 3 + k % 2
        chain = Chain(
            lengths=tuple(float(v) for v in rng.uniform(1.0, 3.0, dof)),
            radius=float(rng.choice([0.02, 0.1])),
            base=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), 0.0),
            yaw=float(rng.uniform(-math.pi, math.pi)),
            signs=tuple(int(s) for s in rng.choice([-1, 1], dof)),
            name=f"edge{k}",
        )
        arm = Arm(chain.write(tmp_path))
        reach = sum(chain.lengths)
        discs = [
            ((float(x), float(y)), float(r)) for x, y, r in zip(*rng.uniform(-reach, reach, (2, 4)), rng.uniform(0.2, 1.0, 4), strict=True)
        ]
        engine = ClearanceEngine([Obstacle(c, r) for c, r in discs], arm)
        margin = float(rng.choice([0.0, 0.1]))
        for _ in range(10):
            qa = rng.uniform(-math.pi, math.pi, dof)
            qb = qa + rng.uniform(-0.6, 0.6, dof)
            check = certify_edge(engine, qa, qb, margin)
            s = np.linspace(0.0, 1.0, 4001)[:, None]
            dense = vector_clearances(chain, qa + s * (qb - qa), discs)
            if check.clear:
                assert check.bound > margin
                assert check.bound <= dense.min() + 1e-9
                clear += 1
                tight += check.bound < margin + 0.5
            else:
                at = float(vector_clearances(chain, qa + check.where * (qb - qa), discs).min())
                if check.bound <= margin:  # a sample at or below the margin (else undecided at the resolution)
                    assert at <= margin + 1e-9 and abs(at - check.bound) <= 1e-9
                    blocked += 1
    assert clear >= 30 and blocked >= 10 and tight >= 10, (clear, blocked, tight)


def test_an_edge_between_nodes_of_one_branch_keeps_the_elbow_sign(tmp_path):
    chain = Chain(lengths=(2.0, 1.5, 1.0), signs=(1, -1, 1), yaw=0.7, name="branch")
    arm = Arm(chain.write(tmp_path))
    rng = np.random.default_rng(3)
    kept = 0
    for _ in range(400):
        qa, qb = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        for elbow in (1, -1):
            if node_ok(arm, qa, elbow) and node_ok(arm, qb, elbow) and same_branch(arm, qa, qb, elbow):
                s = np.linspace(0.0, 1.0, 1001)[:, None]
                p = oracle_joint_positions(chain, qa + s * (qb - qa))
                u1, u2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 1]
                sine = (u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]) / (2.0 * 1.5)
                assert np.all(elbow * sine >= MIN_SINE - 1e-12)
                kept += 1
    assert kept >= 30, kept
