"""Robot-furniture contacts in HOIAssist-v0 episodes: how often the robot presses on furniture.

Usage: python benchmarks/furniture_contacts.py [--episodes 24] [--seed 0] [--predictor oracle]

Runs the assistance benchmark's episodes (episode ``i``: subject ``1 + (seed + i) % 6``, reset
seed ``seed + i``, 150 s limit) and prints, per episode, the human's wait, deliveries, and the
control steps at which a robot geom other than the finger pads touches furniture with a normal
force above 5 N (the pads touch the table when they set an object down), with the peak force and
the robot and furniture bodies involved; then the totals. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from _machine import machine_description  # noqa: E402

from hoi_assist_env.envs import HOIAssistEnv  # noqa: E402
from hoi_assist_env.envs.policy import PredictorPolicy  # noqa: E402
from hoi_assist_env.evaluation.assistance import N_SUBJECTS, run_assist_episode  # noqa: E402
from hoi_assist_env.predictors import make_predictor  # noqa: E402
from hoi_assist_env.world.collision import FURNITURE, ROBOT  # noqa: E402

#: Normal force (N) above which a contact counts.
FORCE_N = 5.0


class FurnitureContacts:
    """Per control step: whether a non-pad robot geom touches furniture above :data:`FORCE_N`."""

    def __init__(self) -> None:
        self.steps = 0
        self.peak_n = 0.0
        self.pairs: collections.Counter = collections.Counter()
        self._force = np.zeros(6)

    def __call__(self, env: HOIAssistEnv, *_args) -> None:
        m, d = env.session.world.model, env.session.world.data
        touching = False
        for k in range(d.ncon):
            contact = d.contact[k]
            g1, g2 = contact.geom1, contact.geom2
            if {int(m.geom_contype[g1]), int(m.geom_contype[g2])} != {FURNITURE, ROBOT}:
                continue
            robot, furniture = (g1, g2) if m.geom_contype[g1] == ROBOT else (g2, g1)
            body = m.body(m.geom_bodyid[robot]).name
            if "finger" in body:
                continue
            mujoco.mj_contactForce(m, d, k, self._force)
            if self._force[0] > FORCE_N:
                touching = True
                self.peak_n = max(self.peak_n, float(self._force[0]))
                self.pairs[(body, m.body(m.body_rootid[m.geom_bodyid[furniture]]).name)] += 1
        self.steps += touching


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--predictor", default="oracle", help="a predictor that needs no training")
    args = parser.parse_args()
    if args.episodes < 1 or args.seed < 0:
        parser.error("--episodes must be >= 1 and --seed >= 0")
    print(machine_description())
    env = HOIAssistEnv(max_episode_seconds=150.0, privileged_info=True)  # run_assist_episode reads the truth
    policy = PredictorPolicy(make_predictor(args.predictor))
    total_steps, touched = 0, 0
    for i in range(args.episodes):
        seed = args.seed + i
        subject = 1 + seed % N_SUBJECTS
        contacts = FurnitureContacts()
        scores = run_assist_episode(env, policy, seed, subject, contacts)["scores"]
        total_steps += contacts.steps
        touched += contacts.steps > 0
        pairs = ", ".join(f"{r}-{f} x{n}" for (r, f), n in contacts.pairs.most_common(3))
        print(
            f"seed {seed} subject {subject}: wait {scores['human_wait_s']:.1f} s, deliveries "
            f"{scores['deliveries']}, failed {scores['failed_fetches']}; furniture contact on "
            f"{contacts.steps} steps (peak {contacts.peak_n:.0f} N){': ' + pairs if pairs else ''}",
            flush=True,
        )
    env.close()
    print(
        f"in all: {total_steps} control steps with a robot-furniture contact, in {touched} of {args.episodes} episodes"
    )


if __name__ == "__main__":
    main()
