"""The RT-DAC/USB2 I/O board path: the paper's setup, the controller on the PC.

:mod:`~.codec` (the 504-byte frames), :mod:`~.profile` (how a crane is wired to the board,
``profiles/inteco_2d.toml``), :mod:`~.backends` (usb / udp / memory behind one interface),
:mod:`~.sim_board` (the simulated board with the nonlinear crane, served over UDP),
the PC control loop is :mod:`crane_servo.experiments.rtdac_run`. Guide: ``docs/guides/rtdac.md``.
"""
