"""Summarise a stick flight (MAVSDK-Python's examples/manual_control.py run unmodified against
coax-sitl) from its ULog (the simulator's truth) and .tlog (STATUSTEXT times): the modes, the
Position phase's range, speeds, attitudes and tracking error. docs/mavlink.md "Sticks".

    python bench/manual_control_flight.py LOG_DIR        (the newest .ulg there)
"""

import glob
import sys

import numpy as np
import pyulog
from pymavlink import mavutil

f = sorted(glob.glob(sys.argv[1] + '/*.ulg'))[-1]
u = pyulog.ULog(f)


def d(name):
    return u.get_dataset(name).data


tru, att, st = d('vehicle_local_position_groundtruth'), d('vehicle_attitude_groundtruth'), d('vehicle_status')
sp = d('trajectory_setpoint')
t0 = tru['timestamp'][0]
c = mavutil.mavlink_connection(f[:-4] + '.tlog')
texts = []
while (m := c.recv_match(type='STATUSTEXT')) is not None:
    texts.append((m._timestamp, m.text))
T0 = texts[0][0]
for ts, tx in texts:
    print(f"  tlog +{ts - T0:6.2f} s  {tx}")
ns, tst = st['nav_state'], st['timestamp']
chg = [0] + [i for i in range(1, len(ns)) if ns[i] != ns[i - 1]]
for i in chg:
    print(f"  nav_state {ns[i]:2d} from t={(tst[i] - t0) * 1e-6:6.2f} s")
POSCTL = 2
pos_i = [i for i in chg if ns[i] == POSCTL]
t_pos = tst[pos_i[0]]
t_end = tst[[i for i in chg if tst[i] > t_pos][0]]
sel = (tru['timestamp'] >= t_pos) & (tru['timestamp'] <= t_end)
x, y, z = tru['x'][sel], tru['y'][sel], tru['z'][sel]
vx, vy, vz = tru['vx'][sel], tru['vy'][sel], tru['vz'][sel]
print(f"Position mode {(t_pos - t0) * 1e-6:.2f} → {(t_end - t0) * 1e-6:.2f} s ({(t_end - t_pos) * 1e-6:.1f} s)")
print(f"  entry NED ({x[0]:.2f}, {y[0]:.2f}, {z[0]:.2f}) m; exit ({x[-1]:.2f}, {y[-1]:.2f}, {z[-1]:.2f}) m")
print(f"  horizontal range N [{x.min():.2f}, {x.max():.2f}] E [{y.min():.2f}, {y.max():.2f}] m; "
      f"height [{-z.max():.2f}, {-z.min():.2f}] m")
print(f"  max horizontal speed {np.hypot(vx, vy).max():.2f} m/s, climb {(-vz).max():.2f}, descent {vz.max():.2f} m/s")
asel = (att['timestamp'] >= t_pos) & (att['timestamp'] <= t_end)
q0, q1, q2, q3 = (att[f'q[{i}]'][asel] for i in range(4))
roll = np.degrees(np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 ** 2 + q2 ** 2)))
pitch = np.degrees(np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1, 1)))
yaw = np.degrees(np.unwrap(np.arctan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 ** 2 + q3 ** 2))))
print(f"  max |roll| {np.abs(roll).max():.2f}°, |pitch| {np.abs(pitch).max():.2f}°, yaw [{yaw.min():.1f}, {yaw.max():.1f}]°")
ssel = (sp['timestamp'] >= t_pos) & (sp['timestamp'] <= t_end)
i = np.searchsorted(tru['timestamp'], sp['timestamp'][ssel]).clip(0, len(tru['timestamp']) - 1)
e = np.sqrt((sp['position[0]'][ssel] - tru['x'][i]) ** 2 + (sp['position[1]'][ssel] - tru['y'][i]) ** 2 + (sp['position[2]'][ssel] - tru['z'][i]) ** 2)
print(f"  setpoint − truth: RMS {np.sqrt((e ** 2).mean()) * 100:.1f} cm, max {e.max() * 100:.1f} cm")
print(f"end of log: truth NED ({tru['x'][-1]:.2f}, {tru['y'][-1]:.2f}, {tru['z'][-1]:.2f}) m at t={(tru['timestamp'][-1] - t0) * 1e-6:.1f} s")
