# maxon servo controllers (motor drivers) for the sizing screen and step 3 (biped_ocp.catalog.drivers).
#
# One entry per product. SI units: V, A, s, Hz. Fields:
#   key                          short name used in problem files (actuators.driver.model)
#   name, order_number           maxon product name and order (part) number
#   supply_voltage_v             nominal supply (bus) voltage range +V_CC [min, max]
#   max_output_voltage_fraction  max. output voltage / +V_CC (PWM duty limit of the output stage)
#   continuous_current_a         output current I_cont
#   peak_current_a               output current I_max (short time)
#   peak_current_duration_s      how long I_max may flow
#   pwm_frequency_hz             PWM frequency of the output stage
#   provenance                   per field: "source:<ID>" (figure read from that document in the
#                                sources section) or "recalled" (maxon's published figure as
#                                remembered, not re-read from a datasheet for this file; check
#                                before relying on it)
#
# The figures are the datasheet ratings at 25 C ambient; maxon derates the continuous current
# above about 45 C (see each hardware reference).

sources:
  ESCON50_5_HW: "maxon, ESCON 50/5 Servo Controller P/N 409510, Hardware Reference rel5536 (Nov. 2015), sec. 3.2 Determination of Power Supply: 10-50 VDC, continuous max. 5 A, short-time (<20 s) max. 15 A, max. PWM duty cycle 98 %, max. voltage drop 1 V at 5 A"
  ESCON_MODULE50_5_HW: "maxon, ESCON Module 50/5 Servo Controller P/N 438725, Hardware Reference rel9051 (2021-08), sec. 2.1 Technical Data: 10-50 VDC, output voltage max. 0.98 x V_CC, I_cont/I_max (<20 s) 5 A/15 A, PWM 53.6 kHz"
  EPOS4_50_5_HW: "maxon, EPOS4 50/5 Positioning Controller P/N 546047, Hardware Reference rel11726 (2023-07), sec. 2.1 Technical Data: 10-50 VDC, output voltage max. 0.9 x V_CC, I_cont/I_max (<15 s) 5 A/15 A, PWM 50 kHz"

drivers:
  - key: "ESCON 50/5"
    name: "ESCON 50/5 servo controller (4-Q, DC and EC motors)"
    order_number: "409510"
    supply_voltage_v: [10.0, 50.0]
    max_output_voltage_fraction: 0.98
    continuous_current_a: 5.0
    peak_current_a: 15.0
    peak_current_duration_s: 20.0
    pwm_frequency_hz: 53600.0
    provenance: {supply_voltage_v: "source:ESCON50_5_HW", max_output_voltage_fraction: "source:ESCON50_5_HW",
                 continuous_current_a: "source:ESCON50_5_HW", peak_current_a: "source:ESCON50_5_HW",
                 peak_current_duration_s: "source:ESCON50_5_HW", pwm_frequency_hz: "recalled"}
  - key: "ESCON Module 50/5"
    name: "ESCON Module 50/5 servo controller (OEM plug-in module)"
    order_number: "438725"
    supply_voltage_v: [10.0, 50.0]
    max_output_voltage_fraction: 0.98
    continuous_current_a: 5.0
    peak_current_a: 15.0
    peak_current_duration_s: 20.0
    pwm_frequency_hz: 53600.0
    provenance: {supply_voltage_v: "source:ESCON_MODULE50_5_HW", max_output_voltage_fraction: "source:ESCON_MODULE50_5_HW",
                 continuous_current_a: "source:ESCON_MODULE50_5_HW", peak_current_a: "source:ESCON_MODULE50_5_HW",
                 peak_current_duration_s: "source:ESCON_MODULE50_5_HW", pwm_frequency_hz: "source:ESCON_MODULE50_5_HW"}
  - key: "EPOS4 50/5"
    name: "EPOS4 50/5 positioning controller"
    order_number: "546047"
    supply_voltage_v: [10.0, 50.0]
    max_output_voltage_fraction: 0.9
    continuous_current_a: 5.0
    peak_current_a: 15.0
    peak_current_duration_s: 15.0
    pwm_frequency_hz: 50000.0
    provenance: {supply_voltage_v: "source:EPOS4_50_5_HW", max_output_voltage_fraction: "source:EPOS4_50_5_HW",
                 continuous_current_a: "source:EPOS4_50_5_HW", peak_current_a: "source:EPOS4_50_5_HW",
                 peak_current_duration_s: "source:EPOS4_50_5_HW", pwm_frequency_hz: "source:EPOS4_50_5_HW"}
  - key: "ESCON 36/2 DC"
    name: "ESCON 36/2 DC servo controller (DC motors)"
    order_number: "403112"
    supply_voltage_v: [10.0, 36.0]
    max_output_voltage_fraction: 0.98
    continuous_current_a: 2.0
    peak_current_a: 4.0
    peak_current_duration_s: 4.0
    pwm_frequency_hz: 53600.0
    provenance: {supply_voltage_v: "recalled", max_output_voltage_fraction: "recalled", continuous_current_a: "recalled",
                 peak_current_a: "recalled", peak_current_duration_s: "recalled", pwm_frequency_hz: "recalled"}
  - key: "ESCON 36/3 EC"
    name: "ESCON 36/3 EC servo controller (EC motors)"
    order_number: "414533"
    supply_voltage_v: [10.0, 36.0]
    max_output_voltage_fraction: 0.98
    continuous_current_a: 2.7
    peak_current_a: 9.0
    peak_current_duration_s: 4.0
    pwm_frequency_hz: 53600.0
    provenance: {supply_voltage_v: "recalled", max_output_voltage_fraction: "recalled", continuous_current_a: "recalled",
                 peak_current_a: "recalled", peak_current_duration_s: "recalled", pwm_frequency_hz: "recalled"}
  - key: "ESCON 70/10"
    name: "ESCON 70/10 servo controller (4-Q, DC and EC motors)"
    order_number: "422969"
    supply_voltage_v: [10.0, 70.0]
    max_output_voltage_fraction: 0.98
    continuous_current_a: 10.0
    peak_current_a: 30.0
    peak_current_duration_s: 4.0
    pwm_frequency_hz: 53600.0
    provenance: {supply_voltage_v: "recalled", max_output_voltage_fraction: "recalled", continuous_current_a: "recalled",
                 peak_current_a: "recalled", peak_current_duration_s: "recalled", pwm_frequency_hz: "recalled"}
  - key: "EPOS4 Module 50/8"
    name: "EPOS4 Module 50/8 positioning controller (OEM plug-in module; the Compact 50/8 has the same ratings)"
    order_number: "504384"
    supply_voltage_v: [10.0, 50.0]
    max_output_voltage_fraction: 0.9
    continuous_current_a: 8.0
    peak_current_a: 30.0
    peak_current_duration_s: 10.0
    pwm_frequency_hz: 50000.0
    provenance: {supply_voltage_v: "recalled", max_output_voltage_fraction: "recalled", continuous_current_a: "recalled",
                 peak_current_a: "recalled", peak_current_duration_s: "recalled", pwm_frequency_hz: "recalled"}
  - key: "EPOS4 70/15"
    name: "EPOS4 70/15 positioning controller"
    order_number: ""  # not recalled reliably; look it up before ordering
    supply_voltage_v: [10.0, 70.0]
    max_output_voltage_fraction: 0.9
    continuous_current_a: 15.0
    peak_current_a: 30.0
    peak_current_duration_s: 10.0
    pwm_frequency_hz: 50000.0
    provenance: {supply_voltage_v: "recalled", max_output_voltage_fraction: "recalled", continuous_current_a: "recalled",
                 peak_current_a: "recalled", peak_current_duration_s: "recalled", pwm_frequency_hz: "recalled"}
