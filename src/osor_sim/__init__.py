"""osor_sim: the simulated hand, an emulator of the valve controller firmware and the hand's IMUs.

``plant`` is the physics (pneumatics, joints, IMUs), ``firmware`` the controller's behaviour on the
wire (protocol v1, pressure regulation, watchdog), ``pty_server`` runs both in real time behind a
pseudo-terminal. Everything but the server is pure and takes time as an argument.
"""
