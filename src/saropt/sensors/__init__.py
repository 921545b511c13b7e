"""Sensor models sharing one interface: :class:`saropt.sensors.base.SensorModel`."""

from saropt.sensors.base import SensorModel

__all__ = ["SensorModel"]
