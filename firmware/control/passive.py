"""Passive settings: a fixed coil current (soft, medium, firm from the parameters)."""


class Passive:
    def __init__(self, ma):
        self.ma = ma

    def command(self, s):
        return self.ma


def soft(params, period_ns):
    return Passive(params["soft_ma"])


def medium(params, period_ns):
    return Passive(params["medium_ma"])


def firm(params, period_ns):
    return Passive(params["firm_ma"])
