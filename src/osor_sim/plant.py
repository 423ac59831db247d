"""Physics of the simulated hand: chamber pneumatics, AOB actuators, joint motion and IMU samples.

Pneumatics. Each of the 12 lines is an isothermal gas volume V = V_line(angles) + tubing, filled
through its fill valve from the pressure pump and emptied through its exhaust valve into the vacuum
line. Valve flow follows ISO 6358: normal volume flow q = C p_up phi(p_down / p_up) with
phi = 1 below the critical ratio b (choked) and sqrt(1 - ((r - b) / (1 - b))^2) above it. Mass
balance: d(p V) = p_atm (q_in - q_out) dt, so a moving joint changes its line's pressure too.
Each line's valves are sized to it: the configured conductances are the smallest line's, and a line
of k times its volume at rest has valves of k times their conductance. Every line then fills and
empties with the same time constant (a distal line feeds two chambers and holds 2.5 times a
proximal one), and moves the same pressure per control period, which the regulation's deadband is
set against.

Actuators. Hysteresis (Prandtl-Ishlinskii) on each line pressure gives the effective pressures; the
fast path of the AOB model (osor_actuator.FastHand, chamber coupling included) gives the
quasi-static joint angles; each joint follows with a first-order lag, and stops where a segment
meets one of the scene's objects, a finger sliding along it where friction cannot hold its tip
(``osor_sim.contact``; the actuators' moments there from the fast path's tables). The plant's
hand is one seeded "print" of the nominal design (per-chamber modulus and rest-angle spread).

IMUs. ``osor_sim.imu``: specific force (gravity and each IMU point's acceleration, from the segment
tree and the wrist's motion) and angular rate in each chip's own frame, with noise, drifting gyro
bias, accelerometer bias and mounting error. One seeded Generator feeds every random draw.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

from osor_actuator import FastHand, load_fast_path_settings, load_hand_model, load_hysteresis
from osor_actuator.hysteresis import PlayHysteresis
from osor_actuator.model_config import ManufacturingSpread
from osor_kinematics import HandKinematics
from osor_kinematics.rotations import from_yaw_pitch_roll
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS

from .contact import Contacts, HandContact
from .imu import ImuBank, PointAccelerations
from .settings import PneumaticSettings, SimSettings
from .wrist import WristMotion

#: Joints closer than this to their quasi-static angles count as settled.
SETTLED_RAD = 1e-9
#: Longer steps are integrated in sub-steps of at most this length.
MAX_SUBSTEP_S = 2e-3


def valve_flow(
    conductance: float | np.ndarray, upstream_pa: np.ndarray, downstream_pa: np.ndarray, critical: float
) -> np.ndarray:
    """ISO 6358 normal volume flow (m^3/s at the reference pressure) from absolute pressures; 0 if reversed."""
    ratio = downstream_pa / upstream_pa
    subsonic = np.sqrt(np.maximum(1.0 - ((ratio - critical) / (1.0 - critical)) ** 2, 0.0))
    flow = conductance * upstream_pa * np.where(ratio <= critical, 1.0, subsonic)
    return np.where(upstream_pa > downstream_pa, flow, 0.0)


class HandPlant:
    """State and dynamics of the 12 lines, 12 joints and 13 IMUs."""

    def __init__(
        self,
        settings: SimSettings,
        actuators: FastHand,
        hysteresis: PlayHysteresis,
        kinematics: HandKinematics,
        rng: np.random.Generator,
    ) -> None:
        self.settings = settings
        self.actuators = actuators
        self.hysteresis = hysteresis
        mounted = from_yaw_pitch_roll(np.array(settings.mounting_yaw_pitch_roll_rad))
        self.kinematics = kinematics = dataclasses.replace(kinematics, palm_base_in_world=mounted)
        self.rng = rng
        self.pressure_pa = np.zeros(NUM_CHAMBERS)  # gauge, true line pressures
        self.hysteresis.reset(self.pressure_pa)
        self.angle_rad = actuators.angles(self.pressure_pa)[0]
        self.velocity_rad_s = np.zeros(NUM_CHAMBERS)
        self.saturated = np.zeros(NUM_CHAMBERS, dtype=bool)
        self._volume_m3 = self._line_volumes()
        pneumatics = settings.pneumatics
        sized = self._volume_m3 / self._volume_m3.min()  # each line's valves against the smallest line's
        self._conductance = np.array([[pneumatics.fill_conductance], [pneumatics.exhaust_conductance]]) * sized
        self._upstream = np.full((2, NUM_CHAMBERS), pneumatics.supply_pressure_pa + pneumatics.atmosphere_pa)
        self._downstream = np.full((2, NUM_CHAMBERS), pneumatics.vacuum_pressure_pa + pneumatics.atmosphere_pa)
        self._settled = False
        faults = settings.faults
        self._leak = None if faults.leak_channel is None else (faults.leak_channel, faults.leak_conductance)
        # The IMUs' noise has a stream of its own, so that the pressure sensors' draws, and with them
        # every valve decision, do not depend on how many periods are computed per wake-up.
        self.imus = ImuBank(settings.imu, kinematics, rng, noise_rng=np.random.default_rng([settings.seed, 4]))
        self.wrist = WristMotion(settings.wrist, rng)
        self._accelerations = PointAccelerations()
        self._resting: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # (T, 13, 3, 3): the segment orientations at each of the last imu_samples call's T samples
        self.world_from_segment = kinematics.segment_orientations(self.angle_rad)[None]
        self.time_s = 0.0
        self._effective_pa = self.pressure_pa
        self.contact = None
        if settings.objects:
            self.contact = HandContact(kinematics, settings.objects)
            self.contact.check_clear(self.angle_rad)

    @property
    def leaking(self) -> bool:
        """A leak is modelled: the lines are never still."""
        return self._leak is not None

    @property
    def settled(self) -> bool:
        """Joints at rest and valves closed after the last step: nothing moves until a valve opens."""
        return self._settled

    def _line_volumes(self) -> np.ndarray:
        return self.actuators.line_volumes(self.angle_rad) + self.settings.pneumatics.tubing_volume_m3

    def step(self, dt_s: float, fill_open: np.ndarray, exhaust_open: np.ndarray) -> None:
        """Advance pneumatics and joints by ``dt_s`` with the given valve states."""
        self.time_s += dt_s
        valves_closed = not (fill_open.any() or exhaust_open.any()) and self._leak is None
        if valves_closed and self._settled:
            # Closed lines, joints at rest: pressures, hysteresis and angles are stationary (exactly,
            # as long as no leak is modelled), so there is nothing to integrate.
            return
        start = self.angle_rad
        # A long step (a simulator starved of CPU catching up with wall time) is integrated in
        # sub-steps; the velocity is the step's mean, so integrating the gyros over it is exact.
        substeps = max(1, int(np.ceil(dt_s / MAX_SUBSTEP_S)))
        for _ in range(substeps):
            target = self._advance(dt_s / substeps, fill_open, exhaust_open)
        self.velocity_rad_s = (self.angle_rad - start) / dt_s
        self._settled = valves_closed and float(np.abs(target - self.angle_rad).max()) < SETTLED_RAD
        if self._settled:
            self.angle_rad = target
            self.velocity_rad_s = np.zeros(NUM_CHAMBERS)

    def _advance(self, dt_s: float, fill_open: np.ndarray, exhaust_open: np.ndarray) -> np.ndarray:
        """One sub-step of pneumatics, hysteresis and joint lag; returns the quasi-static angles."""
        self._step_pneumatics(dt_s, fill_open, exhaust_open, self.settings.pneumatics)
        self._effective_pa = self.hysteresis.update(self.pressure_pa)
        target, self.saturated = self.actuators.angles(self._effective_pa)
        blend = 1.0 - np.exp(-dt_s / self.settings.mechanical_time_constant_s)
        proposed = self.angle_rad + blend * (target - self.angle_rad)
        if self.contact is not None:
            if self.contact.waiting:
                self.contact.place_waiting(self.angle_rad)
            proposed = self.contact.resolve(self.angle_rad, proposed)
            proposed = self.contact.slide(
                proposed, functools.partial(self.actuators.held_moments_nm, self._effective_pa)
            )
            target = np.where(self.contact.stopped, proposed, target)  # an object is where it rests
        self.angle_rad = proposed
        return target

    def contacts(self) -> Contacts | None:
        """What the scene's objects feel now (None without objects): the normal force on each, from
        the moments the actuators exert on the joints the objects hold back."""
        if self.contact is None:
            return None
        return self.contact.contacts(self.angle_rad, self.held_moments_nm())

    def held_moments_nm(self) -> np.ndarray:
        """The moment each actuator exerts now on whatever holds its joint where it is (12,): 0 at
        a free joint's equilibrium, what an object held back by contact feels."""
        return self.actuators.held_moments_nm(self._effective_pa, self.angle_rad)

    def _step_pneumatics(self, dt_s: float, fill: np.ndarray, exhaust: np.ndarray, p: PneumaticSettings) -> None:
        line = self.pressure_pa + p.atmosphere_pa
        supply, vacuum = p.supply_pressure_pa + p.atmosphere_pa, p.vacuum_pressure_pa + p.atmosphere_pa
        # Row 0: fill valves (supply -> line), row 1: exhaust valves (line -> vacuum), in one evaluation.
        self._upstream[1] = line
        self._downstream[0] = line
        flow = valve_flow(self._conductance, self._upstream, self._downstream, p.critical_pressure_ratio)
        net = fill * flow[0] - exhaust * flow[1]
        if self._leak is not None:
            channel, conductance = self._leak
            atmosphere = np.array([p.atmosphere_pa])
            net[channel] -= valve_flow(conductance, line[channel : channel + 1], atmosphere, p.critical_pressure_ratio)[
                0
            ]
        volume = self._line_volumes()
        gas = line * self._volume_m3 + p.atmosphere_pa * net * dt_s  # p V, isothermal
        # An open valve never drives the line past the pressure it connects to.
        line = np.clip(gas / volume, vacuum, supply)
        self._volume_m3 = volume
        self.pressure_pa = line - p.atmosphere_pa

    def measured_pressure_pa(self, periods: int | None = None) -> np.ndarray:
        """What the controller's pressure sensors read now: noisy and quantised; with ``periods``,
        the readings (periods, 12) of that many periods over which the line pressures stay as they
        are (the same draws as that many single readings)."""
        shape = NUM_CHAMBERS if periods is None else (periods, NUM_CHAMBERS)
        noisy = self.pressure_pa + self.rng.normal(0.0, self.settings.pressure_noise_pa, shape)
        resolution = self.settings.pressure_resolution_pa
        return np.round(noisy / resolution) * resolution if resolution > 0 else noisy

    def imu_samples(
        self, time_s: np.ndarray, dt_s: np.ndarray, angle_rad: np.ndarray, velocity_rad_s: np.ndarray, settled: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(specific force m/s^2, angular rate rad/s, valid) of the 13 IMUs in their sensor frames, each
        (T, 13, ...), after T steps that ended at ``time_s`` (T,) with these joint states (T, 12);
        ``settled``: the joints were at rest through all of them.

        One batched evaluation for all T: the controller steps its valves period by period, but
        what the IMUs see depends only on the joint motion, so it is computed once per wake-up."""
        if settled and not self.wrist.settings.enabled:
            # A hand at rest on a still wrist: the segment poses are constant, so is gravity in them.
            if self._resting is None:
                world, omega, _ = self._segment_motion(time_s[-1:], dt_s[-1:], angle_rad[-1:], velocity_rad_s[-1:])
                self._resting = world, np.zeros_like(omega), np.zeros_like(omega)
            shape = (time_s.size, NUM_IMUS)
            world, omega, accel_world = (np.broadcast_to(part, shape + part.shape[2:]) for part in self._resting)
        else:
            self._resting = None
            world, omega, accel_world = self._segment_motion(time_s, dt_s, angle_rad, velocity_rad_s)
        self.world_from_segment = world
        return self.imus.sample(world, omega, accel_world, self.imus.advance_bias(dt_s))

    def _segment_motion(
        self, time_s: np.ndarray, dt_s: np.ndarray, angle_rad: np.ndarray, velocity_rad_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment orientations, body rates and the IMU points' world accelerations, each (T, 13, ...)."""
        kinematics = self.kinematics
        if not self.wrist.settings.enabled:
            world, omega = kinematics.segment_motion(angle_rad, velocity_rad_s)
            return world, omega, self._accelerations.update(kinematics.imu_positions(world), dt_s)
        wrist, wrist_rate = self.wrist.orientation(time_s)
        palm = kinematics.palm_base_in_world @ wrist
        world, omega = kinematics.segment_motion(angle_rad, velocity_rad_s, palm, wrist_rate)
        accel_world = self._accelerations.update(kinematics.imu_positions(world), dt_s)
        return world, omega, accel_world + self.wrist.acceleration_m_s2(time_s)[:, None, :]


def build_plant(settings: SimSettings, kinematics: HandKinematics, config_directory: Path | None = None) -> HandPlant:
    """A plant whose hand is one seeded print of the configured design."""
    actuators, rng_state = _printed_hand(config_directory, settings.spread, settings.seed)
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state  # as after the print's draws, so the rest of the plant draws on
    return HandPlant(settings, actuators, load_hysteresis(config_directory), kinematics, rng)


@functools.lru_cache(maxsize=8)
def _printed_hand(
    config_directory: Path | None, spread: ManufacturingSpread, seed: int
) -> tuple[FastHand, dict[str, object]]:
    """One seeded print's fast path, and the generator's state after its draws. Tabulating it takes
    over a second and the tables are never changed, so a process builds each print once (a test
    suite builds the same simulated hand many times)."""
    rng = np.random.default_rng(seed)
    model = load_hand_model(config_directory, spread=spread, rng=rng)
    fast = load_fast_path_settings(config_directory)
    return FastHand(model, fast.low_pa, fast.high_pa, fast.points, fast.interpolation), rng.bit_generator.state
