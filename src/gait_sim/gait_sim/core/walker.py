"""Closed-loop walker: multibody + contact + gait controller, stepped at a fixed dt."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.anthropometrics import Subject
from gait_sim.core.contact import ContactParams, Floor, PointContact
from gait_sim.core.controller import SIDES, GaitController, GaitParams
from gait_sim.core.foot import SoleGeometry
from gait_sim.core.gait_reference import GaitReference
from gait_sim.core.integrator import Integrator, StepResult
from gait_sim.core.multibody import FOOT, HAT, NDOF, SHANK, THIGH, PlanarBiped

Array = NDArray[np.float64]


@dataclass
class WalkerStep:
    """One closed-loop step: the physics result plus controller output and events."""

    t: float
    result: StepResult
    tau: Array
    events: list[tuple[str, str]]


class Walker:
    """The simulated subject walking on a floor."""

    def __init__(self, subject: Subject, sole: SoleGeometry, floor: Floor,
                 gait: GaitParams, contact: ContactParams | None = None,
                 dt: float = 0.001, ref: GaitReference | None = None,
                 compiled: bool | None = None) -> None:
        self.biped = PlanarBiped(subject)
        self.sole = sole
        self.ref = ref or GaitReference.load()
        self.controller = GaitController(
            self.ref, gait, subject.leg_length, subject.mass, subject.height,
            (subject.thigh_length, subject.shank_length, float(sole.local[-1, 0]),
             float(sole.local[-1, 1])))
        n = sole.local.shape[0]
        self.integrator = Integrator(self.biped, sole, floor,
                                     PointContact(2 * n, contact or ContactParams()), dt,
                                     compiled)
        self.n = n
        self.t = 0.0
        self.normal_load = {"left": 0.0, "right": 0.0}
        self.slipping = {"left": False, "right": False}
        self.slip_onset = {"left": -1.0, "right": -1.0}   # truth onset of the current slip
        self.slip_distance = {"left": 0.0, "right": 0.0}  # how far it slid [m]
        self.harness_force = 0.0
        self.harness_released = False   # set at the first slip: the guide never aids a recovery
        self.x0 = 0.0
        self.initial_state()

    def pose_at_phase(self, phase_left: float) -> Array:
        """Generalized coordinates of the reference pose, hip at the origin."""
        q = np.zeros(NDOF)
        q[2 + HAT] = self.controller.p.hat_lean
        for side, ph in (("left", phase_left), ("right", phase_left + 0.5)):
            thigh = self.ref.angle("thigh", ph)[0]
            knee = self.ref.angle("knee", ph)[0]
            ankle = self.ref.angle("ankle", ph)[0]
            q[2 + THIGH[side]] = thigh
            q[2 + SHANK[side]] = thigh + knee
            q[2 + FOOT[side]] = thigh + knee - ankle
        return q

    def initial_state(self, phase_left: float = 0.3) -> None:
        """Left mid-stance of the reference, walking at the commanded speed."""
        ctl = self.controller
        q = self.pose_at_phase(phase_left)
        rate = 1.0 / ctl.T
        qd = (self.pose_at_phase(phase_left + 1e-4) - q) / 1e-4 * rate
        qd[2 + HAT] = 0.0
        c, s = self.biped.trig(q)
        pk = self.integrator.sole_points.evaluate(c, s, q, qd)
        left = slice(0, self.n)
        q[1] = -float(np.min(pk.pos[left, 1])) - 0.002
        # hip velocity such that the loaded left sole does not move
        lowest = int(np.argmin(pk.pos[left, 1]))
        qd[0] = -pk.vel[lowest, 0]
        qd[1] = -pk.vel[lowest, 1]
        self.integrator.q, self.integrator.v = q, qd
        self.x0 = float(q[0])
        self.x_ref = self.x0
        ctl.state.lead = "left"
        ctl.state.t_hs = -phase_left * ctl.T
        ctl.state.swing = {"left": False, "right": True}

    def harness(self, q: Array, v: Array) -> Array | None:
        """Saturated horizontal guide force at the hip (a treadmill-harness stand-in).

        ``F_x = sat(k (x_0 + v_d t - x_h) + c (v_d - ẋ_h), ±F_max)``; zero when
        ``harness_max_force`` is 0. It keeps the average progression on the commanded speed
        but, being weak (a few % of body weight), cannot hold a real slip or fall.
        """
        g = self.controller.p
        if g.harness_max_force <= 0.0 or self.harness_released:
            self.harness_force = 0.0
            return None
        v_cmd = g.commanded_speed(self.t)
        self.x_ref += v_cmd * self.integrator.dt
        m = self.biped.total_mass / 75.0     # guide tuned for 75 kg, scaled with body mass
        fx = m * (g.harness_k * (self.x_ref - float(q[0]))
                  + g.harness_c * (v_cmd - float(v[0])))
        lim = g.harness_max_force * m
        q_ext = np.zeros(NDOF)
        q_ext[0] = self.harness_force = min(max(fx, -lim), lim)
        return q_ext

    def step(self) -> WalkerStep:
        """Advance the closed loop by one dt."""
        integ = self.integrator
        q, v = integ.q, integ.v
        prep = integ.prepare()
        self.last_prep = prep
        com, com_vel = prep.com, prep.com_vel
        if prep.ankle_x is not None:
            # compiled path: the kernels' controller and step
            events = self.controller.update_events(self.t, self.normal_load, self.slipping,
                                                   self.slip_onset, prep.ankle_x,
                                                   self.slip_distance)
            out = self.controller.torques_compiled(
                self.t, q, v, com, com_vel, prep.ankle_x,
                (self.normal_load["left"], self.normal_load["right"]))
            tau, kp, kd = out[0], out[1], out[2]
        else:
            ankles = prep.sole.pos
            ankle_x = {"left": float(np.mean(ankles[: self.n, 0])),
                       "right": float(np.mean(ankles[self.n :, 0]))}
            events = self.controller.update_events(
                self.t, self.normal_load, self.slipping, self.slip_onset,
                (ankle_x["left"], ankle_x["right"]), self.slip_distance)
            tau, kp, kd = self.controller.torques(self.t, q, v, com, com_vel, ankle_x,
                                                  self.normal_load)
        q_ext = self.harness(q, v)
        res = integ.step(tau, kp, kd, q_ext, prep)
        if res.normal_load is not None:
            self.normal_load = {"left": res.normal_load[0], "right": res.normal_load[1]}
        else:
            fz = res.applied[:, 1]
            self.normal_load = {"left": float(fz[: self.n].sum()),
                                "right": float(fz[self.n :].sum())}
        t = self.t
        self.t += integ.dt
        return WalkerStep(t=t, result=res, tau=tau, events=events)


__all__ = ["SIDES", "Walker", "WalkerStep"]
