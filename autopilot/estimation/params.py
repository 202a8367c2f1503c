"""Parameters of the state estimator: EST_TYPE and PX4's EKF2_* names (docs/estimation.md).

Units follow the registry's SI rule (rad, m, s) except where PX4's name carries its own unit
(EKF2_*_DELAY in ms, EKF2_MAG_DECL in degrees, as PX4 has them). EST_TYPE is read when the
autopilot starts (as PX4's estimator selection, it takes effect at the next start).
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.params import Param, ParamRegistry, param

EST_TRUTH, EST_EKF = 0, 1
EST_NAMES = {EST_TRUTH: "truth", EST_EKF: "ekf"}

#: the simulator's default GPS latency [ms]; EKF2_GPS_DELAY defaults to it (a test keeps them equal)
DEFAULT_GPS_DELAY_MS = 110.0
#: the simulator's Earth field declination at the default home [deg] (a test keeps them equal)
DEFAULT_MAG_DECL_DEG = 3.0

ESTIMATOR_PARAMS: tuple[Param, ...] = (
    param("EST_TYPE", "enum", EST_EKF, unit="", description=(
        "State estimator the controller flies on: ekf (IMU + GPS + baro + mag, the default) or "
        "truth (the simulator's full state, the paper's assumption); read at start-up"),
        choices=EST_NAMES),
    param("EKF2_HGT_REF", "enum", 0, description=(
        "Height reference: Baro (GPS height not fused; the baro offset fixed at start-up) or GPS "
        "(GPS height fused, the baro offset estimated: RTK receivers). Ours is Baro, PX4's GPS: on the "
        "standard receiver's metre of vertical error a hover at 1 m hits the ground (docs/estimation.md)"),
        choices={0: "Baro", 1: "GPS"}),
    param("EKF2_PREDICT_US", int, 10000, 2000, 20000, "µs", "EKF prediction period (IMU downsampled to it)"),
    param("EKF2_GPS_CTRL", int, 7, 0, 7, "", (
        "GPS aiding, bitmask: 1 horizontal position, 2 height (fused with EKF2_HGT_REF = GPS), "
        "4 velocity (0: GPS not fused, its delay not in the fusion horizon; PX4's bit 8, dual-"
        "antenna heading, is not simulated)")),
    param("EKF2_GPS_DELAY", float, DEFAULT_GPS_DELAY_MS, 0.0, 300.0, "ms", "GPS measurement delay relative to the IMU"),
    param("EKF2_BARO_DELAY", float, 0.0, 0.0, 300.0, "ms", "Barometer delay relative to the IMU"),
    param("EKF2_MAG_DELAY", float, 0.0, 0.0, 300.0, "ms", "Magnetometer delay relative to the IMU"),
    param("EKF2_GYR_NOISE", float, 0.015, 0.0001, 0.1, "rad/s", "Rate gyro noise for the covariance prediction"),
    param("EKF2_ACC_NOISE", float, 0.35, 0.01, 1.0, "m/s²", "Accelerometer noise for the covariance prediction"),
    param("EKF2_GYR_B_NOISE", float, 1e-3, 0.0, 0.01, "rad/s/√s", "Gyro bias random walk (density)"),
    param("EKF2_ACC_B_NOISE", float, 3e-3, 0.0, 0.1, "m/s²/√s", "Accelerometer bias random walk (density)"),
    param("EKF2_BARO_BNOISE", float, 0.02, 0.0, 1.0, "m/√s", "Barometer offset random walk (baro drift, density)"),
    param("EKF2_GYR_B_LIM", float, 0.15, 0.0, 0.4, "rad/s", (
        "Gyro bias learning limit per axis (PX4's): a larger rate offset is a gyro fault that "
        "the heading innovations show, not a bias to learn")),
    param("EKF2_GBIAS_INIT", float, 0.1, 0.0, 0.2, "rad/s", "1σ of the gyro bias at start-up"),
    param("EKF2_ABIAS_INIT", float, 0.2, 0.0, 0.5, "m/s²", "1σ of the accelerometer bias at start-up (calibrated IMU: smaller)"),
    param("EKF2_GPS_P_NOISE", float, 0.5, 0.005, 10.0, "m", "GPS position noise floor (the receiver's eph/epv if larger; PX4's 0.5 is a standard receiver's, an RTK user lowers it)"),
    param("EKF2_GPS_V_NOISE", float, 0.3, 0.01, 5.0, "m/s", "GPS velocity noise"),
    param("EKF2_GPS_B_TAU", float, 60.0, 0.0, 600.0, "s", (
        "Ours, not PX4's: correlation time of the GPS position error above EKF2_GPS_P_NOISE (the part "
        "of the receiver's eph/epv above the floor, estimated as a Gauss-Markov error state instead of "
        "fused as white noise, so the reported position σ is true; 0: all white, as PX4)")),
    param("EKF2_BARO_NOISE", float, 0.3, 0.01, 15.0, "m", (
        "Barometric height noise. Ours is 0.3, PX4's 3.5: on the barometer as the height reference, 3.5 "
        "leaves the height 18 cm off through a landing (issue 28's 10 cm check, docs/estimation.md)")),
    param("EKF2_HEAD_NOISE", float, 0.05, 0.01, 1.0, "rad", (
        "Magnetic heading noise. Ours is 0.05, PX4's 0.3 (for its heading-only fallback; PX4 fuses "
        "the 3-axis field by default): on 0.3 a 0.3 rad/s gyro offset is never flagged and the "
        "vehicle flies off and tips over, a 0.4 G hard-iron step is absorbed (docs/parameters.md)")),
    param("EKF2_MAG_DECL", float, DEFAULT_MAG_DECL_DEG, -180.0, 180.0, "deg", "Magnetic declination (east positive) at home"),
    param("EKF2_MAG_TYPE", "enum", 1, description=(
        "Magnetometer fusion: 0 3-axis (the field in the body, earth-field and body-bias states, "
        "the reference field from the world magnetic model at home: PX4's Automatic in flight), "
        "1 heading only (the sample's horizontal angle against EKF2_MAG_DECL). Ours is 1, PX4's 0 "
        "(docs/estimation.md, 'Heading')"), choices={0: "3-axis", 1: "Heading"}),
    param("EKF2_MAG_NOISE", float, 0.05, 0.001, 1.0, "gauss", "Magnetometer noise per axis (3-axis fusion)"),
    param("EKF2_MAG_E_NOISE", float, 1e-3, 0.0, 0.1, "gauss/s", "Earth magnetic field process noise (3-axis)"),
    param("EKF2_MAG_B_NOISE", float, 0.3, 0.0, 1.0, "gauss/s", "Magnetometer body bias process noise (3-axis)"),
    param("EKF2_MAG_GATE", float, 3.0, 1.0, 20.0, "SD", "Gate of the 3-axis magnetometer innovations"),
    param("EKF2_MAG_CHECK", int, 1, 0, 3, "", (
        "Field checks against the world magnetic model, bitmask: 1 strength within "
        "EKF2_MAG_CHK_STR, 2 inclination within EKF2_MAG_CHK_INC; a failing sample is not fused "
        "and counts as a failed magnetometer test (3-axis fusion)")),
    param("EKF2_MAG_CHK_STR", float, 0.2, 0.0, 1.0, "gauss", "Field strength check tolerance"),
    param("EKF2_MAG_CHK_INC", float, 20.0, 0.0, 90.0, "deg", "Field inclination check tolerance"),
    param("EKF2_GPS_P_GATE", float, 5.0, 1.0, 20.0, "SD", "Gate of the GPS position innovations"),
    param("EKF2_GPS_V_GATE", float, 5.0, 1.0, 20.0, "SD", "Gate of the GPS velocity innovations"),
    param("EKF2_BARO_GATE", float, 5.0, 1.0, 20.0, "SD", "Gate of the baro height innovations"),
    param("EKF2_HDG_GATE", float, 2.6, 1.0, 20.0, "SD", "Gate of the heading innovations"),
    param("EKF2_REQ_EPH", float, 3.0, 0.01, 100.0, "m", "GPS usable: horizontal accuracy below this"),
    param("EKF2_REQ_EPV", float, 5.0, 0.01, 100.0, "m", "GPS usable: vertical accuracy below this"),
    param("EKF2_REQ_NSATS", int, 6, 4, 50, "", "GPS usable: at least this many satellites"),
    param("EKF2_NOAID_TOUT", float, 5.0, 0.5, 60.0, "s", "Position reset to GPS when it returns after this long without aiding"),
    param("EKF2_NOAID_NOISE", float, 10.0, 0.5, 50.0, "m",
          "Unaided beyond EKF2_NOAID_TOUT: the held position fused with this σ (PX4's fake position)"),
    param("EKF2_RST_TOUT", float, 2.0, 0.2, 60.0, "s", "Position / yaw reset after innovations rejected this long (GPS jump, mag)"),
    param("EKF2_TAU_VEL", float, 0.25, 0.05, 5.0, "s", "Output predictor time constant, attitude and velocity"),
    param("EKF2_TAU_POS", float, 0.25, 0.05, 5.0, "s", "Output predictor time constant, position"),
    param("EKF2_ALIGN_T", float, 1.0, 0.1, 30.0, "s", "Alignment: time at rest before the attitude counts as aligned"),
    param("EKF2_DIV_VAR", float, 100.0, 1.0, 1e6, "m²", "Divergence: horizontal position variance above this while aided"),
    param("COM_RST_BLEND_T", float, 3.0, 0.1, 60.0, "s",
          "An estimator reset shifts the references by its step, blended back over this time"),
    # the estimator failsafes (autopilot/commander/failsafe.py rows gps_loss, est_fault)
    param("COM_GPS_LOSS_T", float, 15.0, 0.0, 300.0, "s", "Dead reckoning allowed this long before the GPS-loss action"),
    param("COM_GPS_LOSS_ACT", "enum", 4, description="Action after COM_GPS_LOSS_T of dead reckoning",
          choices={1: "Warn", 2: "Hold", 4: "Land"}),
    param("COM_EST_ACT", "enum", 4, description="Action when the estimator diverged",
          choices={1: "Warn", 4: "Land", 5: "Terminate"}),
    # external vision (motion capture): the simulator's state sample (ODOMETRY), off by default;
    # defined last so that every parameter above keeps its MAVLink index
    param("EKF2_EV_CTRL", int, 0, 0, 15, "", (
        "External vision aiding, bitmask: 1 horizontal position, 2 vertical position, "
        "4 velocity, 8 yaw (0: external vision not fused)")),
    param("EKF2_EV_DELAY", float, 0.0, 0.0, 300.0, "ms",
          "External vision delay: how old its samples are when they arrive (sets the fusion horizon)"),
    param("EKF2_EVP_NOISE", float, 0.1, 0.001, 10.0, "m", "External vision position noise"),
    param("EKF2_EVV_NOISE", float, 0.1, 0.001, 10.0, "m/s", "External vision velocity noise"),
    param("EKF2_EVA_NOISE", float, 0.1, 0.0001, 1.0, "rad", "External vision yaw (angle) noise"),
    param("EKF2_EV_GATE", float, 5.0, 1.0, 20.0, "SD", "Gate of the external vision innovations"),
    # faults from the innovations (autopilot/estimation/faults.py); ours, PX4 has no such name
    param("EST_FAULT_T", float, 2.0, 0.1, 60.0, "s", (
        "A sensor whose innovation test ratio stays above 1 this long is faulty (flagged, "
        "STATUSTEXT, arming refused; a GPS fault is the position-aiding-lost failsafe)")),
)

#: what a user of an RTK receiver sets over PX4's defaults (docs/estimation.md, "EKF2 defaults";
#: `paper_b_ekf` flies with it): the receiver's own 1σ (eph/epv ≈ 1–2 cm fixed) weighs the fix
#: instead of PX4's floor for a standard receiver (0.5 m), PX4's minimum 0.01 m as the floor;
#: the velocity noise at about twice the F9P-class receiver's 0.02–0.03 m/s (our filter takes no
#: speed accuracy from the receiver, PX4 would take the larger of the two)
RTK_TUNING: dict[str, float] = {"EKF2_GPS_P_NOISE": 0.01, "EKF2_GPS_V_NOISE": 0.05}

#: EKF2_EV_CTRL bits (PX4's order)
EV_HPOS, EV_VPOS, EV_VEL, EV_YAW = 1, 2, 4, 8
#: EKF2_GPS_CTRL bits (PX4's order)
GPS_HPOS, GPS_HGT, GPS_VEL = 1, 2, 4


def define_estimator_params(reg: ParamRegistry) -> None:
    reg.define_all(ESTIMATOR_PARAMS)


@dataclass(frozen=True)
class EkfSettings:
    """The EKF2_* values a filter is built with (a snapshot of the registry)."""

    predict_s: float = 0.01
    hgt_ref_gps: bool = False
    gps_ctrl: int = 7  # EKF2_GPS_CTRL bitmask (GPS_HPOS | GPS_HGT | GPS_VEL)
    gps_delay_s: float = DEFAULT_GPS_DELAY_MS * 1e-3
    baro_delay_s: float = 0.0
    mag_delay_s: float = 0.0
    gyr_noise: float = 0.015
    acc_noise: float = 0.35
    gyr_b_noise: float = 1e-3
    acc_b_noise: float = 3e-3
    baro_b_noise: float = 0.02
    gbias_init: float = 0.1
    gyr_b_lim: float = 0.15
    abias_init: float = 0.2
    gps_p_noise: float = 0.5
    gps_v_noise: float = 0.3
    gps_b_tau: float = 60.0
    baro_noise: float = 0.3
    head_noise: float = 0.05
    mag_decl_deg: float = DEFAULT_MAG_DECL_DEG
    mag_type: int = 1
    mag_noise: float = 0.05
    mag_e_noise: float = 1e-3
    mag_b_noise: float = 0.3
    mag_gate: float = 3.0
    mag_check: int = 1
    mag_chk_str: float = 0.2
    mag_chk_inc_deg: float = 20.0
    gps_p_gate: float = 5.0
    gps_v_gate: float = 5.0
    baro_gate: float = 5.0
    hdg_gate: float = 2.6
    req_eph: float = 3.0
    req_epv: float = 5.0
    req_nsats: int = 6
    noaid_tout: float = 5.0
    noaid_noise: float = 10.0
    rst_tout: float = 2.0
    tau_vel: float = 0.25
    tau_pos: float = 0.25
    align_t: float = 1.0
    div_var: float = 100.0
    ev_ctrl: int = 0  # EKF2_EV_CTRL bitmask (EV_HPOS | EV_VPOS | EV_VEL | EV_YAW)
    ev_delay_s: float = 0.0
    evp_noise: float = 0.1
    evv_noise: float = 0.1
    eva_noise: float = 0.1
    ev_gate: float = 5.0
    fault_t: float = 2.0

    @property
    def gps_height(self) -> bool:
        """The GPS height is fused (EKF2_HGT_REF = GPS and EKF2_GPS_CTRL bit 2), not only monitored."""
        return self.hgt_ref_gps and bool(self.gps_ctrl & GPS_HGT)

    @classmethod
    def from_registry(cls, reg: ParamRegistry) -> EkfSettings:
        g = reg.get_float
        return cls(
            predict_s=int(reg.get("EKF2_PREDICT_US")) * 1e-6, hgt_ref_gps=int(reg.get("EKF2_HGT_REF")) == 1,
            gps_ctrl=int(reg.get("EKF2_GPS_CTRL")),
            gps_delay_s=g("EKF2_GPS_DELAY") * 1e-3, baro_delay_s=g("EKF2_BARO_DELAY") * 1e-3,
            mag_delay_s=g("EKF2_MAG_DELAY") * 1e-3, gyr_noise=g("EKF2_GYR_NOISE"),
            acc_noise=g("EKF2_ACC_NOISE"), gyr_b_noise=g("EKF2_GYR_B_NOISE"),
            acc_b_noise=g("EKF2_ACC_B_NOISE"), baro_b_noise=g("EKF2_BARO_BNOISE"),
            gbias_init=g("EKF2_GBIAS_INIT"), gyr_b_lim=g("EKF2_GYR_B_LIM"), abias_init=g("EKF2_ABIAS_INIT"),
            gps_p_noise=g("EKF2_GPS_P_NOISE"), gps_v_noise=g("EKF2_GPS_V_NOISE"),
            gps_b_tau=g("EKF2_GPS_B_TAU"),
            baro_noise=g("EKF2_BARO_NOISE"), head_noise=g("EKF2_HEAD_NOISE"),
            mag_decl_deg=g("EKF2_MAG_DECL"), mag_type=int(reg.get("EKF2_MAG_TYPE")),
            mag_noise=g("EKF2_MAG_NOISE"), mag_e_noise=g("EKF2_MAG_E_NOISE"),
            mag_b_noise=g("EKF2_MAG_B_NOISE"), mag_gate=g("EKF2_MAG_GATE"),
            mag_check=int(reg.get("EKF2_MAG_CHECK")), mag_chk_str=g("EKF2_MAG_CHK_STR"),
            mag_chk_inc_deg=g("EKF2_MAG_CHK_INC"), gps_p_gate=g("EKF2_GPS_P_GATE"),
            gps_v_gate=g("EKF2_GPS_V_GATE"), baro_gate=g("EKF2_BARO_GATE"),
            hdg_gate=g("EKF2_HDG_GATE"), req_eph=g("EKF2_REQ_EPH"), req_epv=g("EKF2_REQ_EPV"),
            req_nsats=int(reg.get("EKF2_REQ_NSATS")), noaid_tout=g("EKF2_NOAID_TOUT"),
            noaid_noise=g("EKF2_NOAID_NOISE"),
            rst_tout=g("EKF2_RST_TOUT"), tau_vel=g("EKF2_TAU_VEL"), tau_pos=g("EKF2_TAU_POS"),
            align_t=g("EKF2_ALIGN_T"), div_var=g("EKF2_DIV_VAR"),
            ev_ctrl=int(reg.get("EKF2_EV_CTRL")), ev_delay_s=g("EKF2_EV_DELAY") * 1e-3,
            evp_noise=g("EKF2_EVP_NOISE"), evv_noise=g("EKF2_EVV_NOISE"),
            eva_noise=g("EKF2_EVA_NOISE"), ev_gate=g("EKF2_EV_GATE"), fault_t=g("EST_FAULT_T"),
        )
