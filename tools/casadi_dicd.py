# Side-by-side timing for the closing notes, not part of motus (needs `pip install casadi`):
# CasADi + IPOPT (MUMPS), exact Hessian, the paper's DI-CD for case 1, 7 solves, median.
#   python3 tools/casadi_dicd.py 50
# Compare with `motus solve examples/arm/case1.toml --intervals 50 --quiet` (solve_seconds).
# q at N+1 nodes, ghost nodes q_{-1} = q_1 and q_{N+1} = q_{N-1} (rest at both ends),
# torques from inverse dynamics (model A), |tau| <= 10 at every node, minimize T.
import casadi as ca, time, statistics, sys
N = int(sys.argv[1]) if len(sys.argv) > 1 else 50
a, b, d = 0.32, 0.04, 0.12
def tau(q, qd, qdd):
    c2, s2 = ca.cos(q[1]), ca.sin(q[1])
    M11, M12, M22 = a + 2*b*c2, d + b*c2, d
    h = b*s2
    V1 = -h*(2*qd[0]*qd[1] + qd[1]**2)
    V2 = h*qd[0]**2
    return ca.vertcat(M11*qdd[0] + M12*qdd[1] + V1, M12*qdd[0] + M22*qdd[1] + V2)
opti = ca.Opti()
T = opti.variable()
Q = opti.variable(2, N + 1)
h = T / N
opti.minimize(T)
cons = []
for k in range(N + 1):
    qm = Q[:, k - 1] if k > 0 else Q[:, 1]
    qp = Q[:, k + 1] if k < N else Q[:, N - 1]
    qd = (qp - qm) / (2*h)
    qdd = (qp - 2*Q[:, k] + qm) / h**2
    opti.subject_to(opti.bounded(-10, tau(Q[:, k], qd, qdd), 10))
opti.subject_to(Q[:, 0] == ca.DM([0, -2]))
opti.subject_to(Q[:, N] == ca.DM([1, -1]))
opti.subject_to(opti.bounded(0.1, T, 2.0))
opti.set_initial(T, 0.5)
for k in range(N + 1):
    s = k / N
    opti.set_initial(Q[:, k], ca.DM([s, -2 + s]))
opti.solver("ipopt", {"print_time": False, "record_time": True}, {"print_level": 0, "sb": "yes", "tol": 1e-8})
times, inner = [], []
for _ in range(7):
    t0 = time.perf_counter()
    sol = opti.solve()
    times.append(time.perf_counter() - t0)
    inner.append(opti.stats()["t_wall_total"])
st = opti.stats()
print("solver-only (t_wall_total) median", round(statistics.median(inner)*1e3, 2), "ms")
print(f"N={N} T={sol.value(T):.6f} iterations={st['iter_count']} median={statistics.median(times)*1e3:.1f} ms all={[round(t*1e3,1) for t in times]}")
