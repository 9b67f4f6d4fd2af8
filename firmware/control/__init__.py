"""The control strategies of the seed's §4, one small module each.

A strategy is made from the parameters and the tick period and turns this tick's
``sensing.Signals`` into a coil current command in mA (``command``); the safety layer
limits it afterwards. Sign conventions: velocities up positive, ``v_rel`` = frame minus
rear wheel, positive when the strut extends.
"""
from firmware.control import (antibob, clipped_optimal, groundhook, hybrid, identify, observer,
                              onoff, passive, preview, shaped, skyhook, skyhook_cont, whole_bike)

FACTORIES = {
    "passive-soft": passive.soft, "passive-medium": passive.medium, "passive-firm": passive.firm,
    "onoff": onoff.OnOff, "skyhook": skyhook.Skyhook, "skyhook-cont": skyhook_cont.SkyhookCont,
    "groundhook": groundhook.Groundhook, "hybrid": hybrid.Hybrid, "preview": preview.Preview,
    "antibob": antibob.AntiBob, "clipped-optimal": clipped_optimal.ClippedOptimal,
    "identify": identify.Identify, "shaped": shaped.Shaped, "observer": observer.Observer,
    "whole-bike": whole_bike.WholeBike,
}


def make(name, params, period_ns):
    return FACTORIES[name](params, period_ns)
