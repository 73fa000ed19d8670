"""Classical fourth-order Runge-Kutta for (q', q'') = f(q, q', tau), tau held over the step: the integrator of
both references of `hdrac agree`, the model's (agree.py) and Pinocchio's (agree_pinocchio.py, which runs as a
script in the test venv and imports this module from its own directory)."""


def rk4_step(f, q, qd, tau, dt):
    k1q, k1v = f(q, qd, tau)
    k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau)
    k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau)
    k4q, k4v = f(q + dt * k3q, qd + dt * k3v, tau)
    return q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
