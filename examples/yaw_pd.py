"""A PD outer loop on the magnet's yaw (magnet command level), for the docs.

The arm keeps the magnet over the observed cell (x, y) and the yaw cascade's inner
loops track the yaw this controller asks for: the cell's yaw plus a lead that grows
with the heading error and its rate.
"""


class YawPD:
    """``yaw_des = θ_sw + K_p e + K_d de/dt`` with ``e = θ_ref - θ_sw`` (rad)."""

    def __init__(self, scenario, K_p=1.0, K_d=0.0):
        self.K_p, self.K_d, self.T = K_p, K_d, scenario.control.period
        self.previous = None

    def reset(self):
        self.previous = None

    def __call__(self, obs):
        yaw = obs["swimmer_yaw"]
        e = obs["heading_reference"] - yaw
        rate = 0.0 if self.previous is None else (e - self.previous) / self.T
        self.previous = e
        x, y, _ = obs["swimmer_position"]
        return [x, y, yaw + self.K_p * e + self.K_d * rate]
