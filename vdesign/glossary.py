"""The glossary: every CSV column vdesign writes, named once with its unit and meaning.

Column names carry their unit as a suffix in engineering units a spreadsheet reader uses directly
(``_mm``, ``_bar``, ``_L_min``, ``_cm3_rev``, ``_W``, ``_J``, ``_Hz``, ``_rpm``, ``_pct``, ``_s``, ``_N``, ``_Nm``...).
Inside vdesign everything is SI; :data:`SI_FACTOR` converts an SI value to its column's unit at the IO edge, and
it is the package's one table of unit factors: a table row, a constraint's display unit (:data:`UNIT_TEXT`), a
plot label (:func:`unit_label`) and a state-space model's column suffix (:func:`column_suffix`) all go through it.
Columns that are not quantities (``status``, ``constraint``, ``message``, flags) carry no suffix.

:data:`COLUMNS` names every column once. Families of columns built from other names (a constraint, an energy
term, an identified output, a sweep's study key) have one pattern entry with ``<placeholders>``;
:func:`describe` resolves a column to its line, exact names first, then the patterns.

Examples
--------
>>> to_column_unit(0.0007, "offset_mm")
0.7
>>> round(to_column_unit(1.0e-4, "flow_L_min"), 6)
6.0
>>> unit_of("mean_shaft_torque_Nm"), unit_of("envelope_cm3"), unit_of("status")
('_Nm', '_cm3', '')
>>> describe("rms_error_mm")
'root-mean-square tracking error'
>>> describe("margin_net_flow_pct").split(":")[0]
'margin of design constraint net_flow'
>>> describe("verify_rms_error_mm")
'closed-loop verification of the chosen design: root-mean-square tracking error'
>>> describe("requirements.frequency_Hz").split(",")[0]
'sweep input: the value set for key frequency_Hz of section [requirements]'
>>> describe("no_such_column")
Traceback (most recent call last):
...
KeyError: 'no_such_column: not in the glossary (vdesign.glossary.COLUMNS)'
"""

from __future__ import annotations

import math
import re
from typing import Any

__all__ = [
    "SI_FACTOR",
    "SI_UNIT_SUFFIX",
    "UNIT_TEXT",
    "unit_of",
    "to_column_unit",
    "to_columns",
    "factor",
    "to_unit",
    "column_suffix",
    "unit_text",
    "unit_label",
    "COLUMNS",
    "describe",
]

# multiply an SI value by this factor to express it in the column's unit (unit_of tries the longest suffix first)
SI_FACTOR: dict[str, float] = {
    "_cm3_rev": 1e6,  # m^3/rev -> cm^3/rev
    "_L_min_bar": 6e4 * 1e5,  # m^3/(s Pa) -> L/(min bar)
    "_L_min": 6e4,  # m^3/s -> L/min
    "_m2_s": 1.0,
    "_rad_s": 1.0,  # rad/s (a bandwidth, the SMC's lambda)
    "_1_s2": 1.0,  # 1/s^2 (thesis eq 3-3 model gain, position per unit command)
    "_1_s": 1.0,  # 1/s (an integral gain, a pole)
    "_m_s3": 1.0,  # m/s^3 (a jerk: the SMC's robustness gain k)
    "_m_s2": 1.0,  # m/s^2 (an acceleration: the SMC's boundary layer phi)
    "_m_s": 1.0,
    "_mm_s": 1e3,
    "_mm2": 1e6,
    "_mm": 1e3,
    "_um": 1e6,  # m -> micrometre (a running clearance)
    "_bar": 1e-5,
    "_kPa": 1e-3,
    "_W": 1.0,
    "_J": 1.0,
    "_Hz": 1.0,
    "_rpm": 60.0 / (2.0 * math.pi),  # rad/s -> rpm
    "_pct": 100.0,  # fraction -> percent
    "_s": 1.0,
    "_N": 1.0,
    "_Nm": 1.0,  # N m (torque)
    "_cm3": 1e6,  # m^3 -> cm^3
    "_kg": 1.0,
    "_g": 1e3,
    "_deg": 180.0 / math.pi,  # rad -> degree
    "_dB": 1.0,  # a level 20 log10 |G|, already a number in dB (not a scale of an SI value)
    "_V": 1.0,  # volt (an identified model's input, [plant] input_unit)
    "_model": 1.0,  # an identified model's own unit when the study names none (no conversion)
    "_N_s_m": 1.0,  # N s/m (viscous damping)
    "_N_mm": 1e-3,  # N/m -> N/mm (stiffness)
    "_mm_s3": 1e3,  # m/s^3 -> mm/s^3 (an SMC gain)
    "_mm_s2": 1e3,  # m/s^2 -> mm/s^2
    "_Pa_s": 1.0,  # dynamic viscosity
    "_kg_m3": 1.0,  # density
    "_cm3_bar": 1e6 * 1e5,  # m^3/Pa -> cm^3/bar (compliance)
    "_kg_cm2": 1e4,  # kg m^2 -> kg cm^2 (moment of inertia, as motor datasheets give it)
    "_K": 1.0,  # kelvin (a temperature: an offset unit such as degC has no factor)
    "_MPa": 1e-6,  # Pa -> MPa (a design limit: the piston pump's slipper pressure)
    "_MPa_m_s": 1e-6,  # Pa m/s -> MPa m/s (a pressure-velocity product: the slipper's pv limit)
}

#: Units as a table or a message writes them in text (a constraint's or an objective's unit in check.csv,
#: design.csv, an infeasibility message), by the column suffix whose factor they share; ``""``: the SI unit itself
#: (or no unit), factor 1. :func:`unit_label` reads it backwards for plot labels.
UNIT_TEXT: dict[str, str] = {
    "L/min": "_L_min",
    "bar": "_bar",
    "MPa": "_MPa",
    "MPa m/s": "_MPa_m_s",
    "mm": "_mm",
    "um": "_um",
    "%": "_pct",
    "N": "_N",
    "N m": "_Nm",
    "Hz": "_Hz",
    "m/s": "_m_s",
    "g": "_g",
    "cm^3": "_cm3",
    "mm^2": "_mm2",
    "cm^3/rev": "_cm3_rev",
    "m^2/s": "_m2_s",
    "J": "_J",
    "rpm": "_rpm",
    "deg": "_deg",
    "mm/s^3": "_mm_s3",
    "mm/s^2": "_mm_s2",
    "N/m": "",
    "-": "",
}

#: The column suffix a study quantity of each SI unit is written in (sweep inputs, ``vdesign.batch.sweep``).
SI_UNIT_SUFFIX: dict[str, str] = {
    "m": "_mm",
    "Hz": "_Hz",
    "Pa": "_bar",
    "kg": "_kg",
    "N": "_N",
    "s": "_s",
    "J": "_J",
    "m^3": "_cm3",
    "m^2": "_mm2",
    "m/s": "_m_s",
    "rad/s": "_rpm",
    "m^2/s": "_m2_s",
    "m^3/s": "_L_min",
    "m^3/(s*Pa)": "_L_min_bar",
    "N*s/m": "_N_s_m",
    "N/m": "_N_mm",
    "1/s": "_1_s",
    "1/s^2": "_1_s2",
    "m/s^3": "_mm_s3",
    "m/s^2": "_mm_s2",
    "Pa*s": "_Pa_s",
    "kg/m^3": "_kg_m3",
    "rad": "_deg",
    "m^3/Pa": "_cm3_bar",
    "K": "_K",
}

# every column written by a command, with its meaning (units follow from the suffix); keys with <placeholders>
# are patterns for a family of columns (see describe)
COLUMNS: dict[str, str] = {
    # pump_summary.csv (vdesign pump; the pump columns of sweep.csv with evaluate = "pump")
    "displacement_cm3_rev": "geometric displacement per shaft revolution at maximum offset",
    "pump_constant_m2_s": "pump constant k_p = dQ/dx, flow per metre of stator offset (thesis eq 3-1)",
    "max_flow_L_min": "ideal flow at maximum offset and the study speed",
    "leakage_L_min_bar": "total internal leakage per bar of pressure difference",
    "volumetric_efficiency_pct": "net over ideal flow at the rated pressure and maximum offset",
    "mechanical_efficiency_pct": "ideal over actual shaft torque at the rated pressure and maximum offset",
    "shaft_torque_Nm": "shaft torque at the rated pressure and maximum offset",
    "ripple_pct": "peak-to-peak flow ripple over mean flow at maximum offset",
    "ripple_frequency_Hz": "fundamental frequency of the flow ripple",
    "vane_extension_mm": "largest vane extension out of its slot",
    "tip_speed_m_s": "largest vane tip speed",
    "stator_force_N": "pressure force on the stator ring at the rated pressure",
    "stator_actuator_force_N": "force the stator actuator must supply: the pressure force through the guide friction",
    "width_mm": "pump package width (square body, thesis Fig 2-14)",
    "height_mm": "pump package height (square body: equals the width)",
    "length_mm": "pump package length along the shaft",
    "mass_kg": "estimated pump mass",
    # pump_curve.csv / pump_ripple.csv
    "offset_mm": "stator offset (actual)",
    "flow_L_min": "ideal pump flow",
    "net_flow_L_min": "pump flow less internal leakage at the rated pressure",
    "angle_deg": "rotor angle",
    "swash_angle_deg": "swash-plate angle (piston pump), actual",
    "swash_angle_command_deg": "swash-plate angle commanded by the controller (piston pump)",
    # trajectory.csv (vdesign simulate; a row per control sample)
    "time_s": "time",
    "reference_mm": "reference position",
    "position_mm": "piston position",
    "error_mm": "position minus reference",
    "velocity_mm_s": "piston velocity",
    # trajectory.csv / summary.csv of a velocity loop ([trajectory] quantity = "velocity", vdesign.control.velocity)
    "velocity_reference_mm_s": "velocity reference",
    "velocity_error_mm_s": "piston velocity minus the velocity reference",
    "velocity_measured_mm_s": "velocity the controller measures: filtered difference of the sensed position",
    "velocity_rise_time_s": "longest 10-90 % rise time of the velocity over the reference's steps (steps.csv)",
    "velocity_overshoot_pct": "largest overshoot of the velocity over the reference's steps, percent of the step",
    "velocity_settling_time_s": "longest time over the reference's steps for the velocity to settle within 2 %",
    "velocity_steady_state_error_mm_s": "mean reference minus velocity over the last tenth of the metrics window",
    "velocity_rms_error_mm_s": "rms of velocity minus reference over the metrics window",
    # steps.csv (vdesign simulate; a row per step of the reference as given, vdesign.steps) and the worst step's
    # numbers in summary.csv of a position loop
    "step": "number of the step in the reference, from 1 in time order",
    "onset_s": "first sample at which the reference has left the step's start level",
    "start_level_mm": "reference level before the step (position)",
    "end_level_mm": "reference level after the step (position)",
    "step_size_mm": "end level minus start level (position)",
    "steady_state_error_mm": "mean end level minus position over the last tenth of the step's window",
    "start_level_mm_s": "reference level before the step (velocity)",
    "end_level_mm_s": "reference level after the step (velocity)",
    "step_size_mm_s": "end level minus start level (velocity)",
    "steady_state_error_mm_s": "mean end level minus velocity over the last tenth of the step's window",
    "start_level_<unit>": "reference level before the step, in a state-space model's output unit",
    "end_level_<unit>": "reference level after the step, in a state-space model's output unit",
    "step_size_<unit>": "end level minus start level, in a state-space model's output unit",
    "steady_state_error_<unit>": "mean end level minus output over the last tenth of the step's window, model unit",
    "rise_time_s": "10-90 % rise time of the response over the step size (summary: the longest over the steps)",
    "overshoot_pct": "largest excursion beyond the end level, percent of the step size (summary: the largest)",
    "settling_time_s": "from the onset to staying within 2 % of the step size of the end level (summary: longest)",
    "error_scale_m_s": "velocity error one unit of a velocity PID's error stands for ([controller] error_scale)",
    "command_scale": "velocity PID output that is the full actuator command ([controller] command_scale)",
    "missed_steps": "steps the swashplate stepper lost to a moment above its holding torque (count)",
    "load_force_N": "external load force from the study's load profiles, opposing +x (F_L of velocity-control paper "
    "eq 31)",
    "offset_command_mm": "stator offset commanded by the controller",
    "pressure_a_bar": "absolute pressure in chamber A",
    "pressure_b_bar": "absolute pressure in chamber B",
    "kinetic_energy_J": "kinetic energy of the load m v^2/2",
    "shaft_power_W": "pump shaft input power (thesis eq 5-1), or the valve circuit's supply pump shaft power",
    # trajectory.csv: energy of each plant power term from the start of the run (vdesign.plants.*.POWER_TERMS)
    "energy_shaft_J": "cumulative shaft input energy w tau (thesis eq 5-2)",
    "energy_pump_hydraulic_J": "cumulative hydraulic energy out of the pump, Q_pump (P_a - P_b)",
    "energy_pump_drag_J": "cumulative Couette drag loss in the pump gaps, w x drag torque",
    "energy_pump_friction_J": "cumulative vane-tip friction and seal loss, w x friction torque",
    "energy_leakage_J": "cumulative pump internal leakage loss L_f (P_a - P_b)^2",
    "energy_precompression_J": "cumulative precompression loss of the pump: Q_pump (P_a - P_b) less the enthalpy "
    "its delivered mass gains (about Q dp^2/(2 B); vdesign.hydraulics.density)",
    "energy_compression_J": "cumulative energy into compressing the fluid in the chambers (sum m h - p dV/dt)",
    "energy_viscous_J": "cumulative load viscous damping loss b_p v^2",
    "energy_coulomb_J": "cumulative load Coulomb (seal) friction loss",
    "energy_spring_J": "cumulative energy into the load spring",
    "energy_end_stop_spring_J": "cumulative energy into the cylinder end-stop springs",
    "energy_end_stop_damping_J": "cumulative loss in the cylinder end-stop dampers",
    "energy_external_J": "cumulative work on the outside world (external force, ambient pressure)",
    "energy_supply_shaft_J": "valve circuit: cumulative shaft energy into the supply pump",
    "energy_pump_loss_J": "valve circuit: cumulative loss inside the supply pump (shaft minus hydraulic)",
    "energy_relief_J": "valve circuit: cumulative loss across the supply's relief valve",
    "energy_supply_compression_J": "valve circuit: cumulative energy into compressing the supply volume",
    "energy_supply_hydraulic_J": "valve circuit: cumulative hydraulic energy delivered by the supply",
    "energy_throttle_pa_J": "valve circuit: cumulative throttling loss on the supply-to-A metering edge",
    "energy_throttle_at_J": "valve circuit: cumulative throttling loss on the A-to-tank metering edge",
    "energy_throttle_pb_J": "valve circuit: cumulative throttling loss on the supply-to-B metering edge",
    "energy_throttle_bt_J": "valve circuit: cumulative throttling loss on the B-to-tank metering edge",
    "valve_flow_a_L_min": "circuit: flow from the charge supply into chamber A through its check valve (negative: "
    "back through a piloted-open POCV)",
    "valve_flow_b_L_min": "circuit: flow from the charge supply into chamber B through its check valve",
    "supply_pressure_bar": "circuit: absolute pressure of the charge supply (accumulator gas or charge pump)",
    "energy_check_valve_J": "circuit: cumulative loss in the check valves, sum q_v (p_s - p)",
    "energy_accumulator_J": "circuit: cumulative energy into the accumulator (gas and liquid), -h_s x mass delivered",
    "energy_charge_supply_J": "circuit: cumulative enthalpy the relief-held charge pump delivers, about p_c (q_va + "
    "q_vb)",
    "energy_<term>_J": "cumulative energy of the plant power term <term> from the start of the run",
    # trajectory.csv of a state-space plant ([plant] type = "statespace"): the model's own signals, <unit> from
    # [plant] output_unit / input_unit ("L/min" -> L_min; "model" when the study names none), values unconverted
    "reference_<unit>": "reference of the tracked model output, in the model's output unit",
    "output_<unit>": "tracked model output, in the model's output unit",
    "error_<unit>": "tracked output minus reference, in the model's output unit",
    "command_<unit>": "input commanded by the controller, in the model's input unit",
    "input_<unit>": "input applied to the model (after any delay and limit), in the model's input unit",
    "y<index>_<name>": "state-space model output <index> (<name>), in the model's units",
    "y<index>": "state-space model output <index>, in the model's units",
    # summary.csv (tracking from metrics_start)
    "status": "ok or what went wrong (simulation: diverged/failed; design: the solver's status; sweep: ok, "
    "infeasible or error)",
    "rms_error_mm": "root-mean-square tracking error",
    "max_error_mm": "largest absolute tracking error",
    "rms_error_pct": "rms tracking error as a percentage of the reference amplitude",
    "max_offset_mm": "the design's stator travel x_max, each way (design.csv, sweep.csv)",
    "rms_error_<unit>": "root-mean-square tracking error of a state-space plant's output, in its output unit",
    "max_error_<unit>": "largest absolute tracking error of a state-space plant's output, in its output unit",
    "max_input_<unit>": "largest |input| applied to a state-space plant, in its input unit",
    "saturated_pct": "share of samples with the stator command at its limit",
    "samples": "number of samples (of the run, the log or the segment; in yield.csv the robust samples the yield "
    "counts: all of them for the row all, those that evaluated for a constraint)",
    "cavitation_pct": "share of samples in the metrics window with a chamber within 0.1 bar of the vapour pressure",
    "cavitation_run_pct": "share of samples over the whole run (start included) with a chamber within 0.1 bar of "
    "the vapour pressure (vdesign.cavitation)",
    # summary.csv: the gains the controller ran with (vdesign.control.tuning.gain_columns; design_best.toml too)
    "tuning": "auto: the gains the study left out were tuned to the plant (vdesign.control.tuning); given: all "
    "written in the study",
    "lambda_rad_s": "integral SMC error-dynamics bandwidth lambda (thesis eqs 4-7..4-11)",
    "smc_gain_m_s3": "integral SMC robustness gain k (thesis eq 4-11)",
    "boundary_layer_m_s2": "integral SMC boundary layer phi of sat(s/phi)",
    # summary.csv and verify.csv where the SMC runs: its guarantee (vdesign.control.tuning.robustness_columns)
    "smc_gain_needed_m_s3": "integral SMC gain k the sliding condition needs under the model uncertainty (30 % on "
    "the modulus and the flow gain, f and b bounded over the chamber pressures the duty reaches)",
    "smc_jerk_authority_m_s3": "jerk b u_max the stator's full travel gives the SMC's model (at the softest modulus "
    "the duty reaches): the largest k the actuator delivers",
    "smc_robust": "True when the SMC gain run covers smc_gain_needed_m_s3 and the stator delivers it (the sliding "
    "condition holds); False: the precision bound is a figure, not a guarantee",
    "smc_precision_bound_mm": "guaranteed SMC tracking precision |e| <= 2 phi/lambda^2 (Slotine & Li 1991, sec. 7.2, "
    "the integral surface s = (d/dt + lambda)^3 int e held in |s| <= phi)",
    "smc_within_bound": "True when the measured peak tracking error (max_error_mm) is within smc_precision_bound_mm",
    "kp": "PID proportional gain (command per metre of error: stator offset [m/m] or valve command [1/m])",
    "ki_1_s": "PID integral gain, times kp's unit",
    "kd_s": "PID derivative gain, times kp's unit",
    "derivative_filter_s": "PID derivative filter time constant",
    "model_gain_1_s2": "Smith predictor model gain K of K e^(-L s)/(s (s + p)) (thesis eq 3-3), per command unit",
    "model_pole_1_s": "Smith predictor model pole p (thesis eq 3-3)",
    "model_delay_s": "Smith predictor model delay L (thesis eq 3-3)",
    "phase_margin_deg": "phase margin of the auto-tuned PID loop on its linearised plant (vdesign.control.tuning)",
    "gain_margin": "gain margin of the auto-tuned PID loop on its linearised plant, as a factor (inf: none)",
    "crossover_rad_s": "gain crossover frequency of the auto-tuned PID loop on its linearised plant",
    # summary.csv (energy over the run from metrics_start; vdesign.energy)
    "energy_in_J": "shaft input energy, thesis eq 5-2 (pump shaft, or the valve circuit's supply pump), plus a "
    "charge pump's hydraulic energy in a closed-charged circuit",
    "work_out_J": "positive mechanical work on the load, int max(F v, 0) dt (counts kinetic energy the mass "
    "gives back: not the efficiency's numerator)",
    "thesis_work_J": "actuator work as thesis eq 5-3 defines it, int m |x''| d|x| (absolute values)",
    "efficiency_pct": "useful_work_J over efficiency_input_J (thesis eq 5-4 on the energy the load keeps; in "
    "[0, 100] %, vdesign.energy)",
    "useful_work_J": "energy the load keeps: its viscous and Coulomb dissipation plus positive net external work "
    "(kinetic and spring energy given back is not counted)",
    "efficiency_input_J": "input of the efficiency: net shaft energy (regeneration credited) plus energy an "
    "overrunning load put in plus energy drawn from storage over the window",
    "regenerated_J": "shaft energy the pump returned to the drive while the load drove it (already credited in "
    "energy_in_J)",
    "thesis_efficiency_pct": "thesis_work_J over energy_in_J (thesis eq 5-4 with eq 5-3)",
    "pumping_efficiency_pct": "four-quadrant pumping efficiency: rod work F v over input energy w tau, over the "
    "intervals where the actuator drives the load (F v > 0)",
    "motoring_efficiency_pct": "four-quadrant motoring efficiency: energy given back to the drive, -w tau, over "
    "the work the load puts in, -F v, where the load drives and the shaft gives power back (F v < 0, w tau < 0); "
    "NaN without such intervals",
    "pumping_work_J": "rod work F v over the intervals where the actuator drives the load (F v > 0)",
    "pumping_input_J": "input (shaft) energy over the intervals where the actuator drives the load",
    "motoring_work_J": "work the load puts in, -F v, over the intervals where the unit motors (F v < 0, w tau < 0)",
    "motoring_return_J": "energy given back to the drive, -w tau, over the intervals where the unit motors",
    "energy_per_cycle_J": "input (shaft) energy per period of the measured window",
    "useful_work_per_cycle_J": "useful work (useful_work_J) per period of the measured window",
    "balance_residual_pct": "energy balance residual in percent of the input energy",
    "hydraulic_energy_J": "hydraulic energy out of the pump, int Q_pump (P_a - P_b) dt (or the supply pump's)",
    "balance_residual_J": "input energy minus every balance term (integration error)",
    # energy balance terms (EnergyBalance.columns, vdesign.energy.BALANCE_TERMS), efficiency.csv with a prefix
    "external_work_J": "work on the outside world (external force, ambient pressure)",
    "leakage_loss_J": "pump internal leakage loss L_f (P_a - P_b)^2",
    "precompression_loss_J": "pump precompression loss: shaft hydraulic energy less the enthalpy the delivered mass "
    "gains (about Q dp^2/(2 B))",
    "pump_drag_loss_J": "Couette drag in the pump gaps, w x drag torque",
    "pump_friction_loss_J": "vane-tip friction and seal torque, w x torque",
    "supply_pump_loss_J": "loss inside the supply pump (shaft minus hydraulic)",
    "relief_loss_J": "flow throttled across the supply's relief valve",
    "throttling_loss_J": "throttling across the valve's four metering edges",
    "load_viscous_loss_J": "load damping b_p v^2 (thesis Table II damping coefficient)",
    "load_coulomb_loss_J": "load Coulomb (seal) friction",
    "end_stop_loss_J": "damping of the cylinder end stops",
    "fluid_energy_change_J": "change of compressed-fluid energy (chambers, supply volume)",
    "check_valve_loss_J": "loss in the circuit's check valves (replenishing or pilot-operated), sum Q dp",
    "accumulator_energy_change_J": "change of the energy stored in the circuit accumulator's gas, int p dV",
    "charge_pressure_bar": "absolute charge pressure of the circuit: the study's, or the least that keeps the low "
    "side above vapour pressure plus the margin over the duty (a design output)",
    "kinetic_energy_change_J": "change of the load's kinetic energy m v^2/2",
    "spring_energy_change_J": "change of energy stored in the load spring and the end stops",
    # efficiency.csv (vdesign.comparison; pump_ / valve_ prefix the pump- and valve-controlled systems)
    "frequency_Hz": "frequency: of the sine the actuator tracks (efficiency.csv, response.csv), of the grid point "
    "(loop.csv)",
    # response.csv (vdesign.freqresp: stepped sine on the simulated loop, beside the linear model's)
    "gain_dB": "measured closed-loop gain, fundamental of the position over the reference's, 20 log10",
    "phase_deg": "measured closed-loop phase of the position's fundamental against the reference's (negative: lag)",
    "linear_gain_dB": "the linear model's closed-loop gain, reference to position (vdesign.freqresp.linear_loop)",
    "linear_phase_deg": "the linear model's closed-loop phase, reference to position",
    "linear_command_pct": "command amplitude the linear loop asks at this sine amplitude, share of the actuator's "
    "travel (above 100: it saturates and the linear prediction does not hold)",
    "distortion_pct": "rms of the position minus its fitted fundamental and offset, share of the fundamental's rms",
    "amplitude_mm": "amplitude of the sine",
    "pump_efficiency_pct": "pump system: useful work over efficiency input (efficiency_pct)",
    "pump_useful_work_J": "pump system: energy the load keeps (useful_work_J)",
    "pump_efficiency_input_J": "pump system: input of the efficiency (efficiency_input_J)",
    "pump_regenerated_J": "pump system: shaft energy returned to the drive (regenerated_J)",
    "pump_thesis_efficiency_pct": "pump system: thesis eq 5-3 work over energy in",
    "pump_energy_in_J": "pump system: shaft input energy",
    "pump_hydraulic_energy_J": "pump system: pump hydraulic energy",
    "pump_rms_error_pct": "pump system: rms tracking error, percent of the amplitude",
    "pump_saturated_pct": "pump system: share of samples with the command at its limit",
    "pump_balance_residual_J": "pump system: energy balance residual",
    "pump_balance_residual_pct": "pump system: energy balance residual, percent of the input",
    "pump_status": "pump system: ok or the cause (see vdesign.comparison.EfficiencyPoint)",
    "pump_message": "pump system: one line on the status",
    "pump_external_work_J": "pump system: work on the outside world (external force, ambient pressure)",
    "pump_leakage_loss_J": "pump system: pump internal leakage loss L_f (P_a - P_b)^2",
    "pump_precompression_loss_J": "pump system: pump precompression loss (precompression_loss_J)",
    "pump_pump_drag_loss_J": "pump system: Couette drag in the pump gaps, w x drag torque",
    "pump_pump_friction_loss_J": "pump system: vane-tip friction and seal torque, w x torque",
    "pump_supply_pump_loss_J": "pump system: loss inside the supply pump (shaft minus hydraulic)",
    "pump_relief_loss_J": "pump system: flow throttled across the supply's relief valve",
    "pump_throttling_loss_J": "pump system: throttling across the valve's four metering edges",
    "pump_load_viscous_loss_J": "pump system: load damping b_p v^2 (thesis Table II damping coefficient)",
    "pump_load_coulomb_loss_J": "pump system: load Coulomb (seal) friction",
    "pump_end_stop_loss_J": "pump system: damping of the cylinder end stops",
    "pump_fluid_energy_change_J": "pump system: change of compressed-fluid energy (chambers, supply volume)",
    "pump_kinetic_energy_change_J": "pump system: change of the load's kinetic energy m v^2/2",
    "pump_spring_energy_change_J": "pump system: change of energy stored in the load spring and the end stops",
    "pump_check_valve_loss_J": "pump system: loss in the circuit's check valves (zero for a closed circuit)",
    "pump_accumulator_energy_change_J": "pump system: change of the energy in the circuit accumulator's gas",
    "valve_efficiency_pct": "valve system: useful work over efficiency input (efficiency_pct)",
    "valve_useful_work_J": "valve system: energy the load keeps (useful_work_J)",
    "valve_efficiency_input_J": "valve system: input of the efficiency (efficiency_input_J)",
    "valve_regenerated_J": "valve system: supply shaft energy returned (regenerated_J; zero)",
    "valve_thesis_efficiency_pct": "valve system: thesis eq 5-3 work over energy in",
    "valve_energy_in_J": "valve system: shaft input energy",
    "valve_hydraulic_energy_J": "valve system: pump hydraulic energy",
    "valve_rms_error_pct": "valve system: rms tracking error, percent of the amplitude",
    "valve_saturated_pct": "valve system: share of samples with the command at its limit",
    "valve_balance_residual_J": "valve system: energy balance residual",
    "valve_balance_residual_pct": "valve system: energy balance residual, percent of the input",
    "valve_status": "valve system: ok or the cause (see vdesign.comparison.EfficiencyPoint)",
    "valve_message": "valve system: one line on the status",
    "valve_external_work_J": "valve system: work on the outside world (external force, ambient pressure)",
    "valve_leakage_loss_J": "valve system: pump internal leakage loss L_f (P_a - P_b)^2",
    "valve_precompression_loss_J": "valve system: the supply pump's precompression loss",
    "valve_pump_drag_loss_J": "valve system: Couette drag in the pump gaps, w x drag torque",
    "valve_pump_friction_loss_J": "valve system: vane-tip friction and seal torque, w x torque",
    "valve_supply_pump_loss_J": "valve system: loss inside the supply pump (shaft minus hydraulic)",
    "valve_relief_loss_J": "valve system: flow throttled across the supply's relief valve",
    "valve_throttling_loss_J": "valve system: throttling across the valve's four metering edges",
    "valve_load_viscous_loss_J": "valve system: load damping b_p v^2 (thesis Table II damping coefficient)",
    "valve_load_coulomb_loss_J": "valve system: load Coulomb (seal) friction",
    "valve_end_stop_loss_J": "valve system: damping of the cylinder end stops",
    "valve_fluid_energy_change_J": "valve system: change of compressed-fluid energy (chambers, supply volume)",
    "valve_kinetic_energy_change_J": "valve system: change of the load's kinetic energy m v^2/2",
    "valve_spring_energy_change_J": "valve system: change of energy stored in the load spring and the end stops",
    "valve_check_valve_loss_J": "valve system: loss in check valves (none in the valve circuit: zero)",
    "valve_accumulator_energy_change_J": "valve system: change of accumulator gas energy (none: zero)",
    "pump_work_out_J": "pump system: positive mechanical work on the load (work_out_J)",
    "pump_thesis_work_J": "pump system: thesis eq 5-3 work",
    "valve_work_out_J": "valve system: positive mechanical work on the load (work_out_J)",
    "valve_thesis_work_J": "valve system: thesis eq 5-3 work",
    "pump_peak_offset_mm": "pump system: largest stator offset reached in the run",
    "compared": "both loops completed and track within the tracking limit: only then are their energies compared",
    "in_envelope": "the frequency is at or below the duty frequency the pump was sized for (else its runs are "
    "reported, not failed)",
    "valve_sizing": "the valve baselines' supply pressure, supply pump flow, valve rating and natural frequency, "
    "load-sensing margin and compensator, each stated by the study or sized by its rule",
    "valve_over_pump_energy_pct": "valve circuit's input energy over the pump circuit's (NaN where not compared)",
    "comparison": "one line: the energy ratio, or which loop does not track and why the energies are not compared",
    "pump_<column>": "pump system: <column>",
    "valve_<column>": "valve system: <column>",
    "ls_<column>": "load-sensing valve system (same valve, load-sensing supply pump): <column>",
    "ls_compared": "the pump loop and the load-sensing valve loop both track within the limit",
    "ls_margin_bar": "load-sensing margin: supply pressure over the highest load pressure ([supply] ls_margin or "
    "the drop at which the valve, fully open, passes the peak flow plus its reserve)",
    "ls_max_supply_bar": "load-sensing pump's pressure-compensator setting above tank (its maximum pressure)",
    "valve_savings_pct": "input energy the pump-controlled system saves against the fixed-pressure valve system, "
    "1 - E_pump/E_valve (NaN where not compared)",
    "ls_savings_pct": "input energy the pump-controlled system saves against the load-sensing valve system, "
    "1 - E_pump/E_ls (NaN where not compared)",
    # valve drive check (vdesign.plants.valve_cylinder.check_drive)
    "supply_bar": "valve circuit: supply pressure above tank",
    "needed_supply_bar": "valve circuit: supply pressure above tank needed to hold the peak force (check_drive)",
    "rated_flow_L_min": "valve rating per metering land at its rated pressure drop",
    "needed_rated_flow_L_min": "valve rating the duty needs (check_drive)",
    "needed_flow_L_min": "valve circuit: peak flow the duty needs through the valve (check_drive)",
    "valve_flow_L_min": "valve circuit: flow the valve passes at the available pressure drop (check_drive)",
    "drive_status": "valve circuit: ok or why the valve and supply cannot drive the duty (check_drive)",
    "drive_message": "valve circuit: one line on the drive check",
    # energy balance table (EnergyBalance.to_frame)
    "term": "name of the balance term",
    "energy_J": "energy of the term over the window",
    "share_pct": "the term in percent of the input energy",
    # loop.csv (vdesign simulate of a linear controller; vdesign.control.loop.LoopAnalysis, phases unwrapped)
    "S_<row>_<col>_dB": "magnitude of the output sensitivity S from output <col> to output <row>",
    "S_<row>_<col>_deg": "phase of the output sensitivity S from output <col> to output <row>",
    "T_<row>_<col>_dB": "magnitude of the complementary sensitivity T from output <col> to output <row>",
    "T_<row>_<col>_deg": "phase of the complementary sensitivity T from output <col> to output <row>",
    "CS_<row>_<col>_dB": "magnitude of the control sensitivity K S from output <col> to input <row>",
    "CS_<row>_<col>_deg": "phase of the control sensitivity K S from output <col> to input <row>",
    "Tr_<row>_<col>_dB": "magnitude of the reference response from the reference of <col> to output <row>",
    "Tr_<row>_<col>_deg": "phase of the reference response from the reference of <col> to output <row>",
    "L_<row>_<col>_dB": "magnitude of the loop transfer broken at the plant input, input <col> to input <row>",
    "L_<row>_<col>_deg": "phase of the loop transfer broken at the plant input, input <col> to input <row>",
    # check.csv (vdesign check; a row per constraint) and sensitivity.csv (vdesign design; the best row's)
    "constraint": "name of the design constraint (vdesign.sizing.problem.constraint_registry)",
    "value": "the row's number in its unit column (check: the constraint's value; sensitivity: d objective per "
    "unit change of the limit or parameter; fit: the identified parameter)",
    "limit": "the constraint's limit, in the unit column",
    "unit": "unit of the row's value (and limit, initial, std, ci95_low, ci95_high)",
    "sense": "'>=' or '<=': the constraint holds when value sense limit",
    "margin_pct": "normalised slack of the constraint (value versus limit, relative to the limit) in percent, >= 0 "
    "when met",
    "ok": "True when the constraint is met",
    "name": "what the sensitivity is of: 'constraint <name>', 'bound <variable> lower/upper' or the parameter",
    "kind": "constraint, bound or parameter",
    # design.csv (vdesign design; a row per vane count) and its columns in sweep.csv / pareto.csv
    "vane_count": "number of vanes N",
    "stator_radius_mm": "stator bore radius R",
    "rotor_radius_mm": "rotor radius r",
    "vane_width_mm": "vane thickness W",
    "depth_mm": "axial depth of rotor and stator L",
    "bore_mm": "cylinder bore",
    # design.csv of a piston pump ([design] pump = "piston"; a row per piston count, vdesign.sizing.piston)
    "piston_count": "number of pistons N of a swashplate piston pump",
    "piston_diameter_mm": "piston (bore) diameter d of the piston pump",
    "pitch_radius_mm": "radius R of the piston pitch circle",
    "max_angle_deg": "largest swash angle a_max of the piston pump",
    "speed_rpm": "shaft speed of the designed pump (a design variable when [design] speed gives bounds)",
    "leakage_coefficient_L_min_bar": "total leakage coefficient C_tp of velocity-control paper eq 18 from the "
    "laminar gaps",
    "peak_swash_angle_deg": "largest |swash angle| in the metrics window (piston pump)",
    "objective": "name of the design objective: mass, envelope or input_energy ([design] objective)",
    "objective_g": "the design objective mass, in grams (the unit of its sensitivities)",
    "objective_cm3": "the design objective envelope (package volume)",
    "objective_J": "the design objective input_energy (shaft energy per duty cycle)",
    "envelope_cm3": "volume of the pump's package box (vdesign.pumps.vane.package_envelope)",
    "input_energy_J": "shaft energy per duty cycle from the pump loss model",
    "accepted": "the solve gave a design that meets every constraint",
    "best": "the best accepted row (the design written to design_best.toml)",
    "binding": "the constraints and variable bounds active at the solution, ';'-separated",
    "start": "starting point of the kept solve: gp (geometric start), box<i> (box start) or warm (previous point)",
    "iterations": "IPOPT iterations of the kept solve",
    "margin_<constraint>_pct": "margin of design constraint <constraint>: its normalised slack (value versus "
    "limit, relative to the limit) in percent, >= 0 when met",
    # robust_design.csv (vdesign design with [design] robust: the nominal and the robust design, a row each)
    "design": "which design the row is: nominal (no uncertainty) or robust ([design] robust); in codesign.csv "
    "sequential (run_design) or codesign ([design] method codesign)",
    # codesign.csv (vdesign design with [design] method = "codesign": the sequential and the co-designed pump)
    "loop_<column>": "the co-design's in-problem closed loop over the verification's window "
    "(vdesign.sizing.codesign): <column>",
    "lowest_pressure_bar": "lowest chamber pressure (absolute) in the metrics window",
    "multipliers": "the co-design's binding constraints with their largest IPOPT multiplier (objective fraction "
    "per normalised unit), name=value, space-separated",
    "yield_low_pct": "lower end of the two-sided 95 % Clopper-Pearson interval of yield_pct",
    "yield_high_pct": "upper end of the two-sided 95 % Clopper-Pearson interval of yield_pct",
    "target_yield_pct": "the study's [design] yield_target (blank for corners)",
    "check_samples": "samples of the yield check (0: no sample count given)",
    "check_seed": "seed of the check samples: the design's seed + 1 (-1: none drawn)",
    "corner_margin_<constraint>_pct": "margin of <constraint> at its worst corner of the uncertain ranges",
    "yield_<constraint>_pct": "share of the check samples on which <constraint> holds",
    "backoff_<constraint>_pct": "normalised back-off the robust design solved <constraint> with (0 nominal)",
    # verify.csv (vdesign design: closed-loop verification of the best design; verify_ columns in sweep.csv)
    "tracking_limit_pct": "largest rms tracking error the verification accepts, percent of the amplitude",
    "peak_load_pressure_bar": "largest pressure difference |P_a - P_b| in the metrics window",
    "max_pressure_bar": "the requirement's maximum pressure difference p_max",
    "peak_offset_mm": "largest |stator offset| in the metrics window",
    "offset_used_pct": "peak_offset_mm over the design's maximum offset",
    "cycle_efficiency_pct": "load work per duty cycle over the loss model's shaft energy per cycle",
    "simulation_ok": "the closed-loop simulation completed",
    "tracking_ok": "rms_error_pct within tracking_limit_pct",
    "pressure_ok": "peak_load_pressure_bar within max_pressure_bar",
    "offset_ok": "peak_offset_mm within the design's maximum offset",
    "pass": "every verification item passed",
    "message": "one line on the status",
    # failure criteria of a run (vdesign.criteria): summary.csv of vdesign simulate and verify.csv
    "peak_chamber_pressure_bar": "highest chamber pressure above the atmosphere (gauge) in the metrics window",
    "pressure_limit_bar": "the chamber pressure limit the run is judged against (requirements.max_pressure or "
    "the valve supply's relief; empty when the study states none)",
    "low_pressure_pct": "share of the metrics window with a chamber below vapour pressure + the circuit's margin",
    "low_pressure_limit_pct": "largest share low_pressure_pct may reach (vdesign.criteria.CAVITATION_FRACTION)",
    "command_reversals_Hz": "sign changes per second of the command's increments (those of at least "
    "vdesign.criteria.CHATTER_STEP of the input limit)",
    "reversal_limit_Hz": "most command reversals per second: the reference's own plus CHATTER_SHARE of the "
    "control rate",
    "at_travel_pct": "share of the metrics window with the stator offset at its travel",
    "at_travel_limit_pct": "largest share at_travel_pct may reach when the duty does not need the travel",
    "duty_offset_pct": "offset the duty needs (reference flow, compression, leakage over k_p), percent of the travel",
    "reason": "the failed criteria with their numbers (empty when none failed)",
    "overpressure_ok": "peak_chamber_pressure_bar within pressure_limit_bar",
    "cavitation_ok": "low_pressure_pct within low_pressure_limit_pct",
    "chatter_ok": "command_reversals_Hz within reversal_limit_Hz",
    "saturation_ok": "at_travel_pct within at_travel_limit_pct, or the duty needs the travel",
    "predictions_ok": "every design prediction within its tolerance of the verification run",
    "predictions_missed": "the design predictions outside their tolerance (comma-separated)",
    # verify.csv with operating cases ([[requirements.case]], or the quasi-static duty of a spring): a row per case
    "case": "the operating case the row's run is of: duty, quasi-static (the duty at a quarter of its frequency) or "
    "a [[requirements.case]] name",
    "case_kind": "the case's kind: sine, stall, no-load-velocity, bandwidth or dynamic-stiffness",
    "case_ok": "the case's own measures (peak velocity, gain at the bandwidth, phase lag, stiffness) meet their "
    "targets",
    "velocity_peak_mm_s": "no-load-velocity case: largest |velocity| over the run after its fade-in",
    "velocity_target_mm_s": "no-load-velocity case: the velocity less the design's tracking error limit",
    "bandwidth_gain": "bandwidth case: position over reference amplitude at the bandwidth, stepped sine on the "
    "simulated loop (vdesign.freqresp)",
    "bandwidth_gain_limit": "bandwidth case: the least gain at the bandwidth, 1/sqrt(2) (-3 dB)",
    "phase_lag_deg": "bandwidth case: lag of the position behind the reference at phase_at, stepped sine on the "
    "simulated loop (vdesign.freqresp)",
    "phase_lag_limit_deg": "bandwidth case: the largest phase lag at phase_at the case allows",
    "stiffness_N_mm": "dynamic-stiffness case: the disturbance force over the held position's amplitude at its "
    "frequency (fundamental fitted)",
    "stiffness_target_N_mm": "dynamic-stiffness case: the stiffness the case asks for",
    "linear_bandwidth_gain": "bandwidth case: the linear model's gain at the bandwidth (vdesign.freqresp)",
    "linear_phase_lag_deg": "bandwidth case: the linear model's phase lag at phase_at (vdesign.freqresp)",
    "<quantity>_predicted_<unit>": "the design's prediction of <quantity> (vdesign.sizing.verify.PREDICTED)",
    "<quantity>_simulated_<unit>": "the verification run's value of <quantity>",
    "<quantity>_ratio": "simulated over predicted <quantity>",
    "<quantity>_tolerance_pct": "largest |ratio - 1| accepted for <quantity>",
    "<quantity>_ok": "<quantity>_ratio within its tolerance",
    "verify_reason": "closed-loop verification of the chosen design: the failed items with their numbers "
    "(empty when it passed)",
    "verify_<column>": "closed-loop verification of the chosen design: <column>",
    # sweep.csv / pareto.csv (vdesign sweep; a row per point) and stack.csv (stack = true)
    # robust.csv, yield.csv, quantiles.csv, sensitivity.csv (vdesign robust; vdesign.batch.robust)
    "sample": "number of the sample in the sampling design of vdesign robust (row order of the design)",
    "pass_all": "the sampled pump meets every requirement constraint (and, with --verify, its verification)",
    "pass_<constraint>": "the sampled pump meets design constraint <constraint>",
    "passed": "samples that pass",
    "errors": "samples whose evaluation raised (status error, the reason in robust.csv): they fail 'all'",
    "geometry_message": "why the sampled parts cannot be assembled (empty when they can: pass_geometry)",
    "yield_pct": "share of the samples that pass, percent (robust_design.csv: of the check samples, seed + 1, on "
    "which every constraint holds)",
    "ci_low_pct": "lower end of the yield's exact binomial (Clopper-Pearson) confidence interval, percent",
    "ci_high_pct": "upper end of the yield's exact binomial (Clopper-Pearson) confidence interval, percent",
    "confidence_pct": "confidence level of the interval, percent",
    "statistic": "P5, P50, P95 (percentiles), mean or std (sample standard deviation) of each column below",
    "output": "the robust.csv column whose variance is apportioned",
    "input": "the uncertain study key (dotted path)",
    "method": "how the index was computed: sobol (Saltelli design) or rbd-fast (given samples); in "
    "robust_design.csv the robust method, corners (worst tolerance corners) or yield (target yield by back-off)",
    "S1": "first order sensitivity index: share of the output's variance due to the input alone [-]",
    "S1_conf": "half-width of the 95 % bootstrap confidence interval of S1 [-]",
    "ST": "total order sensitivity index: share of the variance involving the input, interactions included [-]",
    "ST_conf": "half-width of the 95 % bootstrap confidence interval of ST [-]",
    "point": "index of the point in the sweep",
    "key": "hash of the base study and the point's inputs (the journal key for --resume)",
    "error_message": "why the point is not ok (empty when ok)",
    "design_status": "the solver's status of the chosen design",
    "duty_frequency_Hz": "duty-cycle frequency of the requirement",
    "duty_amplitude_mm": "duty-cycle amplitude of the requirement",
    "mean_shaft_power_W": "mean shaft power over the duty cycle (loss model; stack: summed over the pumps)",
    "shaft_speed_rpm": "pump shaft speed",
    "pumps": "number of pumps (cases) on the shaft",
    "pumps_ok": "pumps whose point is ok",
    "pumps_verified": "ok pumps that also passed the closed-loop verification",
    "feasible": "every pump is ok and verified",
    "total_mass_kg": "mass of the ok pumps together",
    "total_envelope_cm3": "package envelope of the ok pumps together",
    "mean_shaft_torque_Nm": "mean torque the common shaft supplies: mean_shaft_power_W over the shaft speed",
    "<section>.<key>": "sweep input: the value set for key <key> of section [<section>], a number in the unit of "
    "the column's suffix (the study key and unit are in manifest.json, runs.sweep.axes); text or a list as written",
    # drive.csv (vdesign check; vdesign.sizing.drive): what the pump asks of its motor, and the motor chosen
    "peak_torque_Nm": "largest |shaft torque| over one duty cycle (loss model)",
    "rms_torque_Nm": "root-mean-square shaft torque over one duty cycle: the motor's thermal load",
    "mean_torque_Nm": "mean shaft torque over one duty cycle",
    "peak_power_W": "largest |shaft power| over one duty cycle",
    "rms_power_W": "root-mean-square shaft power over one duty cycle",
    "limit_torque_Nm": "shaft torque at full offset against the pressure limit p_max",
    "limit_power_W": "shaft power at full offset against the pressure limit p_max",
    "motor": "the catalogue motor chosen: the least continuous torque that meets the thermal, peak and speed checks",
    "motor_continuous_torque_Nm": "the motor's continuous torque (rated torque, else standstill torque M0)",
    "motor_peak_torque_Nm": "the motor's peak torque (empty when its catalogue row gives none)",
    "motor_rated_speed_rpm": "the motor's rated speed",
    "motor_max_speed_rpm": "the motor's maximum speed (the speed limit; above the rated speed the torque falls at "
    "constant power, vdesign.sizing.drive)",
    "motor_continuous_torque_at_speed_Nm": "the motor's continuous torque at the pump speed (its speed-torque curve)",
    "motor_peak_torque_at_speed_Nm": "the motor's peak torque at the pump speed (its speed-torque curve)",
    "motor_inertia_kg_cm2": "the motor's rotor moment of inertia",
    "motor_peak_checked": "the catalogue gives the motor's peak torque, so limit_torque_Nm was checked against it",
    "motor_source": "the datasheet the motor's catalogue row comes from",
    "motor_message": "why no catalogue motor carries the pump (empty when one does)",
    # fit.csv (vdesign identify): pem, a row per segment then a row per parameter
    "segment": "estimation or validation",
    "start_s": "start of the segment",
    "end_s": "end of the segment",
    "parameter": "name of the identified parameter",
    "study_key": "the study-file key the parameter sets (section.key)",
    "initial": "the parameter's initial guess, in the unit column",
    "std": "standard deviation of the estimate, in the unit column",
    "ci95_low": "lower end of the 95 % confidence interval, in the unit column",
    "ci95_high": "upper end of the 95 % confidence interval, in the unit column",
    "rel_std_pct": "std over value",
    # fit.csv: subspace, a row per candidate order
    "order": "candidate model order",
    "singular_value": "singular value of the weighted Hankel matrix at this order",
    "gap_order": "the order after the largest gap in the singular values",
    "chosen": "the order kept for model.toml",
    "bic": "Bayesian information criterion of the order's one-step prediction errors on the validation data "
    "(lower is better; the smallest order within 2 of the best stable order is chosen)",
    "spectral_radius": "largest pole magnitude |z| of the order's A matrix (>= 1: a candidate only with --integrating)",
    "fit_sim_<output>_pct": "fit 100 (1 - NRMSE) of the simulated output <output> on the validation data",
    "fit_pred_<output>_pct": "fit 100 (1 - NRMSE) of the one-step prediction of output <output> on the validation data",
    "fit_<output>_pct": "fit 100 (1 - NRMSE) of the model's simulated output <output> on the segment",
    # fit.csv: residual tests on the validation data (a statistic or a flag, not in the output's unit)
    "whiteness_<output>": "Ljung-Box statistic of the residual of <output> (whiteness test)",
    "white_<output>": "the residual of <output> passes the whiteness test",
    "independence_<output>": "largest cross-correlation statistic of the residual of <output> with an input",
    "independent_<output>": "the residual of <output> is uncorrelated with every input",
}

#: The three systems of efficiency.csv (vdesign.comparison): each has every per-system column of the valve system,
#: and the four-quadrant and per-cycle columns (vdesign.energy), under its prefix.
_SYSTEMS = {"pump_": "pump system", "valve_": "valve system", "ls_": "load-sensing valve system"}
_PER_SYSTEM = (
    "pumping_efficiency_pct",
    "motoring_efficiency_pct",
    "pumping_work_J",
    "pumping_input_J",
    "motoring_work_J",
    "motoring_return_J",
    "energy_per_cycle_J",
    "useful_work_per_cycle_J",
)
COLUMNS |= {
    f"{prefix}{name}": f"{system}: {COLUMNS[name]}" for prefix, system in _SYSTEMS.items() for name in _PER_SYSTEM
}
COLUMNS |= {
    f"ls_{key.removeprefix('valve_')}": f"{_SYSTEMS['ls_']}: {text.removeprefix('valve system: ')}"
    for key, text in list(COLUMNS.items())
    if key.startswith("valve_") and "<" not in key and text.startswith("valve system: ")
}

# regular expression of each placeholder of a pattern entry (any other matches one or more characters)
_PLACEHOLDER_RE: dict[str, str] = {
    "section": r"[a-z][a-z0-9_]*",
    "key": r"[A-Za-z0-9_][A-Za-z0-9_.]*",
    "constraint": r"[a-z][a-z0-9_]*(?:\[[a-z][a-z0-9_-]*\])?",
    "term": r"[a-z][a-z0-9_]*",
    "unit": r"[A-Za-z0-9_]+",
    "index": r"[0-9]+",
    "row": r"[A-Za-z0-9_]+?",
    "col": r"[A-Za-z0-9_]+?",
}


def _compile(pattern: str) -> tuple[re.Pattern[str], tuple[str, ...]]:
    parts = re.split(r"<([a-z]+)>", pattern)
    names = tuple(parts[1::2])
    regex = "".join(
        re.escape(p) if i % 2 == 0 else f"(?P<{p}>{_PLACEHOLDER_RE.get(p, '.+')})" for i, p in enumerate(parts)
    )
    return re.compile(regex), names


_PATTERNS = tuple((_compile(k), text) for k, text in COLUMNS.items() if "<" in k)


def describe(column: str) -> str:
    """The glossary line of ``column``: its exact entry, else the first pattern entry it matches.

    A pattern's ``<placeholder>`` is replaced by the matched part of the name; ``<column>`` must itself be a
    glossary column and is replaced by its line.

    >>> describe("energy_viscous_J")
    'cumulative load viscous damping loss b_p v^2'
    >>> describe("T_y0_y1_dB")
    'magnitude of the complementary sensitivity T from output y1 to output y0'
    >>> describe("fit_sim_position_mm_pct")
    'fit 100 (1 - NRMSE) of the simulated output position_mm on the validation data'
    >>> describe("valve_rms_error_mm")
    'valve system: root-mean-square tracking error'

    Raises
    ------
    KeyError
        ``column`` is neither a glossary name nor matches a pattern.
    """
    if column in COLUMNS and "<" not in column:
        return COLUMNS[column]
    for (regex, names), text in _PATTERNS:
        match = regex.fullmatch(column)
        if match is None:
            continue
        try:
            values = {n: describe(match[n]) if n == "column" else match[n] for n in names}
        except KeyError:
            continue
        for name, value in values.items():
            text = text.replace(f"<{name}>", value)
        return text
    raise KeyError(f"{column}: not in the glossary (vdesign.glossary.COLUMNS)")


def unit_of(column: str) -> str:
    """The unit suffix of a column name, the longest that fits; ``""`` when it has none.

    >>> unit_of("offset_mm"), unit_of("velocity_mm_s"), unit_of("displacement_cm3_rev"), unit_of("ok")
    ('_mm', '_mm_s', '_cm3_rev', '')
    """
    for suffix in _SUFFIXES:
        if column.endswith(suffix):
            return suffix
    return ""


_SUFFIXES = tuple(sorted(SI_FACTOR, key=len, reverse=True))


def to_column_unit(value: Any, column: str) -> Any:
    """Express an SI ``value`` in the unit of ``column``.

    >>> round(to_column_unit(math.pi, "angle_deg"), 9)
    180.0
    """
    suffix = unit_of(column)
    return value * SI_FACTOR[suffix] if suffix else value


def to_columns(row: dict[str, Any]) -> dict[str, Any]:
    """A row (or a table of arrays) of SI values, each expressed in the unit of its column name.

    >>> to_columns({"offset_mm": 0.0007, "pressure_a_bar": 2e5, "status": "ok"})
    {'offset_mm': 0.7, 'pressure_a_bar': 2.0, 'status': 'ok'}
    """
    return {column: to_column_unit(value, column) for column, value in row.items()}


def factor(unit: str) -> float:
    """Factor from SI to ``unit``: a column suffix (``"_bar"``, ``""`` for none) or a unit in text (``"bar"``,
    ``"L/min"``, ``"N m"``, a key of :data:`UNIT_TEXT`).

    >>> factor("_bar"), factor("bar"), factor("N m"), factor("-")
    (1e-05, 1e-05, 1.0, 1.0)

    Raises
    ------
    KeyError
        ``unit`` is neither a suffix of :data:`SI_FACTOR` nor a text of :data:`UNIT_TEXT`.
    """
    suffix = unit if not unit or unit.startswith("_") else UNIT_TEXT.get(unit)
    if suffix is None or (suffix and suffix not in SI_FACTOR):
        raise KeyError(f"{unit}: not a unit of the glossary (vdesign.glossary.SI_FACTOR, UNIT_TEXT)")
    return SI_FACTOR[suffix] if suffix else 1.0


def to_unit(value: Any, unit: str) -> Any:
    """Express an SI ``value`` in ``unit`` (a column suffix or a unit in text, :func:`factor`).

    >>> to_unit(1.0e-4, "L/min"), to_unit(0.5, "%")
    (6.0, 50.0)
    """
    return value * factor(unit)


def column_suffix(unit: str) -> str:
    """The column suffix of a unit as a study writes it (a state-space model's ``output_unit``): the text with
    ``/``, ``*`` and spaces as ``_`` and powers without ``^``; ``"_model"`` for no unit. Columns of a model's own
    unit hold its values unconverted. (Not :data:`UNIT_TEXT`: a model in ``%`` would write ``rms_error_pct``, the
    name of the error relative to the reference.)

    >>> column_suffix("L/min"), column_suffix("m^3/s"), column_suffix("V"), column_suffix("")
    ('_L_min', '_m3_s', '_V', '_model')
    """
    text = unit.strip().replace("/", "_").replace("^", "").replace("*", "_").replace(" ", "_")
    return f"_{text}" if text else "_model"


def unit_text(suffix: str) -> str:
    """The unit of a column suffix in text: its :data:`UNIT_TEXT`, else the suffix with ``/`` for ``_`` (how a
    column name spells a unit, ``flow_L_min``; also how an input CSV's column is read, ``time_ms``).

    >>> unit_text("_pct"), unit_text("_cm3"), unit_text("_L_min"), unit_text("_kg"), unit_text("_mm_s")
    ('%', 'cm^3', 'L/min', 'kg', 'mm/s')
    """
    return _SUFFIX_TEXT.get(suffix, suffix[1:].replace("_", "/"))


def unit_label(suffix: str) -> str:
    """The unit of a column suffix as a plot label writes it: :func:`unit_text` with superscript powers.

    >>> unit_label("_pct"), unit_label("_cm3"), unit_label("_m2_s"), unit_label("_L_min"), unit_label("_kg")
    ('%', 'cm³', 'm²/s', 'L/min', 'kg')
    """
    return unit_text(suffix).replace("^2", "²").replace("^3", "³")


_SUFFIX_TEXT = {suffix: text for text, suffix in UNIT_TEXT.items() if suffix}
