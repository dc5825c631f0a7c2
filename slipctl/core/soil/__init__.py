"""Soil identification: the wheel-soil model's parameters from torque, slip and load
(docs/soil.md): the samples and their excitation (`samples`), the bounded least-squares
fit with its identifiability analysis (`fit`), each wheel's load from the planar
quasi-static model (`loads`).
"""
