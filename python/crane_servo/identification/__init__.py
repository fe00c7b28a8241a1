"""Identification of a crane's axis models from logged experiments.

:mod:`~crane_servo.identification.excitation` designs the experiment (per axis: constant-speed
runs both ways at several speeds around a low-gain position loop, a PRBS voltage on top, a
resonant swing drive for the travel, the hoist once more with an added known load),
:mod:`~crane_servo.identification.player` plays it on the simulated crane (or any plant of the
closed loop's protocol) and writes its logs, :mod:`~crane_servo.identification.estimate` fits
``J``, ``B``, ``K``, ``alpha1``, ``alpha2`` per axis (and the discrete ``a, b, b_d``) by an
output-error fit with confidence intervals, :mod:`~crane_servo.identification.report` prints
and plots the fit.
"""
