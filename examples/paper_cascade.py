"""The paper's controllers written as a Python user controller (drive level).

x/y: the PID with adaptive integral gain of eq. (13) on the joint errors; yaw: the
P / PI / PI heading cascade of eqs. (14)-(16); each output ``tau`` sets the signed PWM
duty ``tau / tau_max`` (eq. 17). Discretised as ``mtbsim.control.pid`` documents
(trapezoidal integral, backward-difference derivative), so that at the compiled
controllers' rate it reproduces the compiled loop.

Run it::

    mtbsim run examples/paper-i-python.toml

or from Python: ``mtbsim.simulate(scenario, controller=PaperCascade(scenario))``.
"""

import math


class AdaptivePID:
    """``u = K_p e + int K_i(e) e dt + K_d de/dt``, ``K_i(e) = 1/(sqrt(K_ia |e|) + 1)``."""

    def __init__(self, K_p, K_ia, K_d, dt):
        self.K_p, self.K_ia, self.K_d, self.dt = K_p, K_ia, K_d, dt
        self.reset()

    def reset(self):
        self.integral = 0.0
        self.previous = None

    def _g(self, e):
        return e / (math.sqrt(self.K_ia * abs(e)) + 1.0)

    def __call__(self, e):
        if self.previous is None:
            derivative = 0.0
        else:
            self.integral += 0.5 * self.dt * (self._g(self.previous) + self._g(e))
            derivative = (e - self.previous) / self.dt
        self.previous = e
        return self.K_p * e + self.integral + self.K_d * derivative


class PaperCascade:
    """The paper's controllers on the rig's measurements, commanding the drives."""

    def __init__(self, scenario):
        c = scenario.control
        g = c.gains
        dt = c.period
        self.tau_max = c.tau_max
        self.K_p31 = g.K_p31
        self.pid_y = AdaptivePID(g.K_py, g.K_iay, g.K_dy, dt)
        self.pid_x = AdaptivePID(g.K_px, g.K_iax, g.K_dx, dt)
        self.rate = AdaptivePID(g.K_p32, g.K_ia32, 0.0, dt)
        self.current = AdaptivePID(g.K_p33, g.K_ia33, 0.0, dt)
        self.ik = None

    def reset(self):
        for loop in (self.pid_y, self.pid_x, self.rate, self.current):
            loop.reset()

    def __call__(self, obs):
        q = obs["joint_position"]
        target = obs["swimmer_joint_target"]  # the joints that put the magnet over the cell
        tau_y = self.pid_y(target[0] - q[0])
        tau_x = self.pid_x(target[1] - q[1])
        rate_ref = self.K_p31 * (obs["heading_reference"] - target[2])
        current_ref = self.rate(rate_ref - obs["joint_velocity"][2])
        tau_yaw = self.current(current_ref - obs["motor_current"][2])
        return [tau_y / self.tau_max, tau_x / self.tau_max, tau_yaw / self.tau_max]
