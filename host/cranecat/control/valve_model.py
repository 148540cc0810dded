"""Inverse valve model: desired joint velocity -> servo counts (deadband compensation).

The form is the plant's (cranecat.plant.crane.valve_velocity) with numbers identified like the
thesis's manual sine tests (§7.2): start of motion per side, span to full opening, flow-curve
exponent, maximum velocity per direction, and their change with the telescope length.

A real valve differs from those numbers (the robustness goal: every parameter +-30 %). Two
online estimators keep the inverse close to the valve actually fitted:
- ValveIdentifier fits the deadband (start of motion) per count side. Jumping a deadband the
  valve does not have is a relay in the loop and limit-cycles with the hydraulic lag; jumping
  too little only slows the start. So it starts soft (below the model) and follows the fit.
- GainEstimator measures delivered / commanded joint velocity per direction well outside the
  deadband and divides the command by it, which keeps the loop gain (and its margin against
  the lag) near the design value when the valve's span or maximum velocity differ.
"""
from __future__ import annotations

from cranecat.pdo.servo import COUNT_MAX, COUNT_MIN
from cranecat.valve import ValveParams

TELESCOPE_FULL_M = 0.20
TELESCOPE_PER_M = 1.0 / TELESCOPE_FULL_M    # q4 -> extension; the value (1.0 / TELESCOPE_FULL_M) had per step


class DeadbandAdapter:
    """Learns how much of the modelled deadband the real valve has, from excess motion.

    Jumping a deadband the valve does not have makes the joint limit-cycle around its
    reference: it travels much further than the reference does. While the joint's travel
    (leaky sum of |dq|) exceeds `travel_ratio` times the reference's, the jump shrinks quickly;
    otherwise it creeps back up, so it settles just below the onset of limit cycling (a valve
    with a larger deadband than modelled lets it grow above 1).
    """

    def __init__(self, low: float, high: float, travel_ratio: float, shrink_per_s: float,
                 grow_per_s: float, floor: float, memory_s: float = 1.0):
        self.factor = 1.0
        self.low, self.high = low, high
        self.travel_ratio = travel_ratio
        self.shrink_per_s = shrink_per_s
        self.grow_per_s = grow_per_s
        self.floor = floor            # travel attributed to encoder quantisation per memory
        self.memory_s = memory_s
        self.travel = 0.0
        self.ref_travel = 0.0
        self._q_last: float | None = None      # last (q, q_ref): two floats, no per-step tuple
        self._ref_last = 0.0

    def update(self, q: float, q_ref: float, dt: float) -> float:
        q_last, ref_last = self._q_last, self._ref_last
        self._q_last, self._ref_last = q, q_ref
        if q_last is None:
            return self.factor
        decay = dt / self.memory_s
        travel = self.travel
        travel += (q - q_last if q > q_last else q_last - q) - travel * decay
        ref_travel = self.ref_travel
        ref_travel += (q_ref - ref_last if q_ref > ref_last else ref_last - q_ref) - ref_travel * decay
        self.travel, self.ref_travel = travel, ref_travel
        factor = self.factor
        if travel > self.travel_ratio * ref_travel + self.floor:
            factor -= self.shrink_per_s * dt
            factor = self.low if factor < self.low else factor
        else:
            factor += self.grow_per_s * dt
            factor = self.high if factor > self.high else factor
        self.factor = factor
        return factor


class GainEstimator:
    """Delivered / commanded joint velocity, per joint direction.

    The command is delayed by the nominal servo + flow lag, then it and the encoder velocity
    go through the same low-pass; the ratio is learnt only while the command is well clear of
    the deadband (|w| > threshold) and both agree in sign."""

    def __init__(self, lag_s: float, filter_s: float, threshold: float, rate_per_s: float,
                 low: float, high: float):
        self.lag_s, self.filter_s, self.threshold = lag_s, filter_s, threshold
        self.rate_per_s, self.low, self.high = rate_per_s, low, high
        self.gain = [1.0, 1.0]           # [positive, negative] joint direction
        self.w_lag = 0.0
        self.w_f = 0.0
        self.v_f = 0.0
        self.q_last: float | None = None
        # Filter coefficients for the loop period, set on the first update (and if dt changes).
        self._dt: float | None = None
        self._a = self._b = 0.0

    def update(self, w: float, q: float, dt: float) -> None:
        q_last = self.q_last
        self.q_last = q
        if q_last is None:
            return
        if dt != self._dt:
            self._dt = dt
            self._a = dt / (self.lag_s + dt)
            self._b = dt / (self.filter_s + dt)
        b = self._b
        w_lag = self.w_lag
        w_lag = self.w_lag = w_lag + (w - w_lag) * self._a
        wf = self.w_f
        wf = self.w_f = wf + (w_lag - wf) * b
        vf = self.v_f
        vf = self.v_f = vf + ((q - q_last) / dt - vf) * b
        threshold = self.threshold
        if wf > threshold and vf > 0.0:
            i = 0
        elif wf < -threshold and vf < 0.0:
            i = 1
        else:
            return
        gain = self.gain
        g = gain[i]
        g = g + (vf / wf - g) * self.rate_per_s * dt
        low, high = self.low, self.high
        gain[i] = low if g < low else high if g > high else g


class ValveIdentifier:
    """Online fit of the valve's deadband scale per count side.

    The nominal valve model (servo lag, spool map with the fitted deadband, flow lag) predicts
    the joint velocity for the counts actually commanded; the prediction, its sensitivity to the
    deadband scale and the encoder velocity go through the same low-pass, and a normalised
    gradient step on the scale reduces the difference. A limit cycle caused by an
    over-compensated deadband is exactly the motion the model does not predict, so it is what
    drives the scale down."""

    def __init__(self, valve: ValveParams, servo_lag_s: float, flow_lag_s: float, flow_lag_q4_gain: float,
                 start: float, low: float, high: float, rate: float, filter_s: float):
        self.v = valve
        self.servo_lag_s, self.flow_lag_s, self.flow_lag_q4_gain = servo_lag_s, flow_lag_s, flow_lag_q4_gain
        self.low, self.high, self.rate, self.filter_s = low, high, rate, filter_s
        self.db = [start, start]      # deadband scale, [count side +, count side -]
        self.servo = 0.0              # modelled servo offset from the spool centre, counts
        self.flow = (0.0, 0.0)        # after the flow lag: velocity, d velocity / d scale
        self.filt = (0.0, 0.0)        # after the measurement low-pass
        self.v_meas = 0.0
        self.q_last: float | None = None
        # Filter coefficients for the loop period, set on the first update (and if dt changes).
        self._dt: float | None = None
        self._a_servo = self._b = self._rate_dt = 0.0
        self._exponent = valve.exponent
        self._shift = valve.deadband_shift_q4
        self._drop = valve.vmax_q4_drop
        sides = []
        for i, count_side in enumerate((1, -1)):
            direction = count_side * valve.sign
            sides.append((direction, valve.deadband_pos if i == 0 else valve.deadband_neg,
                          valve.span_pos if i == 0 else valve.span_neg,
                          valve.vmax_pos if direction > 0 else valve.vmax_neg,
                          valve.deadband_shift_q4 if not (valve.hoist_side and direction != valve.hoist_side)
                          else 0.0))
        self._sides = tuple(sides)

    def _set_dt(self, dt: float) -> None:
        self._dt = dt
        self._a_servo = dt / (self.servo_lag_s + dt)
        self._b = dt / (self.filter_s + dt)
        self._rate_dt = self.rate * dt     # the leading product of the scale step

    def update(self, offset_counts: float, q: float, q4: float, dt: float) -> None:
        extension = q4 * TELESCOPE_PER_M
        extension = 0.0 if extension < 0.0 else 1.0 if extension > 1.0 else extension
        self.update_extension(offset_counts, q, extension, dt)

    def update_extension(self, offset_counts: float, q: float, extension: float, dt: float) -> None:
        """update() with the clamped telescope extension q4 / full already computed (the
        InverseValve hot path computes it once per valve and cycle)."""
        q_last = self.q_last
        self.q_last = q
        if q_last is None:
            return
        if dt != self._dt:
            self._set_dt(dt)
        servo = self.servo
        o = self.servo = servo + (offset_counts - servo) * self._a_servo
        # Per count side: direction, deadband edge, span, vmax, q4 shift of the edge (0.0 on the
        # side that does not shift: edge + 0.0 * extension == edge + 0.0, bit for bit).
        i = 0 if o > 0.0 else 1
        direction, edge, span, vmax, shift = self._sides[i]
        edge = edge + shift * extension
        vmax = vmax * (1.0 - self._drop * extension)
        db = self.db
        beyond = (o if o > 0.0 else -o) - db[i] * edge
        if beyond > 0.0 and o != 0.0:
            opening = beyond / span
            if opening >= 1.0:
                velocity, sensitivity = direction * vmax, 0.0
            else:
                exponent = self._exponent
                velocity = direction * vmax * opening ** exponent
                sensitivity = (-direction * vmax * exponent * opening ** (exponent - 1.0) * edge / span
                               if opening > 1e-6 else 0.0)
        else:
            velocity = sensitivity = 0.0
        a = dt / (self.flow_lag_s * (1.0 + self.flow_lag_q4_gain * extension) + dt)
        b = self._b
        f0, f1 = self.flow
        f0 += (velocity - f0) * a
        f1 += (sensitivity - f1) * a
        p0, p1 = self.filt
        p0 += (f0 - p0) * b
        p1 += (f1 - p1) * b
        self.flow, self.filt = (f0, f1), (p0, p1)
        v_meas = self.v_meas
        v_meas = self.v_meas = v_meas + ((q - q_last) / dt - v_meas) * b
        if o == 0.0:
            return
        error = v_meas - p0
        scale = db[i] + self._rate_dt * error * p1 / (1e-4 + p1 * p1)
        low, high = self.low, self.high
        db[i] = low if scale < low else high if scale > high else scale


class InverseValve:
    def __init__(self, valve: ValveParams, deadband_fraction: float, blend_velocity: float,
                 adapter: DeadbandAdapter | None = None, identifier: ValveIdentifier | None = None,
                 gain: GainEstimator | None = None):
        self.v = valve
        self.identifier = identifier
        self.gain = gain
        self.fraction = deadband_fraction
        self.blend = blend_velocity
        self.adapter = adapter
        self.inv_exponent = 1.0 / valve.exponent
        # Per joint direction (+1, -1): count side, deadband edge, span, vmax, q4 shift, and the
        # count side's index in identifier.db.
        self._direction = {}
        for direction in (1, -1):
            side = direction * valve.sign                 # +1: counts above the spool centre
            edge = valve.deadband_pos if side > 0 else valve.deadband_neg
            span = valve.span_pos if side > 0 else valve.span_neg
            vmax = valve.vmax_pos if direction > 0 else valve.vmax_neg
            shifts = not valve.hoist_side or direction == valve.hoist_side
            self._direction[direction] = (side, edge, span, vmax, valve.deadband_shift_q4 if shifts else 0.0,
                                          0 if side > 0 else 1)
        self._positive, self._negative = self._direction[1], self._direction[-1]
        self._centre = valve.centre
        self._drop = valve.vmax_q4_drop

    def vmax(self, joint_direction: int, q4: float) -> float:
        extension = min(max(q4 / TELESCOPE_FULL_M, 0.0), 1.0)
        return self._direction[joint_direction][3] * (1.0 - self.v.vmax_q4_drop * extension)

    def command(self, w: float, q4: float, q: float, q_ref: float, dt: float) -> int:
        """One control cycle: let the adapter learn from (q, q_ref), return the clamped count."""
        extension = q4 * TELESCOPE_PER_M
        extension = 0.0 if extension < 0.0 else 1.0 if extension > 1.0 else extension
        return self.command_at(w, extension, q, q_ref, dt)

    def command_at(self, w: float, extension: float, q: float, q_ref: float, dt: float) -> int:
        """command() with the clamped telescope extension (q4 / TELESCOPE_FULL_M in [0, 1]),
        which is the same for every valve of a cycle."""
        adapter = self.adapter
        if adapter is not None:
            adapter.update(q, q_ref, dt)
        est = self.gain
        if est is not None:
            est.update(w, q, dt)
            w = w / est.gain[0 if w > 0.0 else 1]
        c = self.counts_at(w, extension)
        # round(float) already returns an int (the same value as int(round(c))).
        c = COUNT_MIN if c < COUNT_MIN else COUNT_MAX if c > COUNT_MAX else round(c)
        ident = self.identifier
        if ident is not None:
            ident.update_extension(c - self._centre, q, extension, dt)
        return c

    def counts(self, w: float, q4: float) -> float:
        """Servo count for joint velocity w at telescope q4 (float; caller rounds and clamps)."""
        extension = q4 * TELESCOPE_PER_M
        extension = 0.0 if extension < 0.0 else 1.0 if extension > 1.0 else extension
        return self.counts_at(w, extension)

    def counts_at(self, w: float, extension: float) -> float:
        """counts() with the clamped telescope extension already computed."""
        if w > 0.0:
            side, edge, span, vmax, shift, side_index = self._positive
            speed = w
        elif w < 0.0:
            side, edge, span, vmax, shift, side_index = self._negative
            speed = -w
        else:
            return self._centre
        adapter = self.adapter
        fraction = self.fraction * adapter.factor if adapter is not None else self.fraction
        edge += shift * extension
        identifier = self.identifier
        if identifier is not None:          # the fitted deadband of this count side
            edge *= identifier.db[side_index]
        ratio = speed / (vmax * (1.0 - self._drop * extension))
        # Beyond the modelled maximum keep opening linearly (up to the servo clamp): a valve
        # that needs more travel than modelled still gets full flow when the loop asks for it.
        opening = ratio if ratio >= 1.0 else ratio ** self.inv_exponent
        # Jump the deadband, but ramp the jump in near zero so quantised feedback does not
        # chatter from one edge to the other.
        jump = fraction * edge
        if speed < self.blend:
            jump *= speed / self.blend
        return self._centre + side * (jump + span * opening)
