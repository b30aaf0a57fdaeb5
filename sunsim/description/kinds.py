"""The sensor kinds a scene may name: the one list a new kind joins (its code is the folder
``sunsim/sensors/<kind>/``, whose ``kind.py`` registers it with
:mod:`sunsim.sensors.registry`)."""

SENSOR_KINDS = ("dss", "qpd", "aps", "psd")
