# Default parameters of sim_node (ROS 2 params-file form): the paper's section 3 values,
# 750 m/s^2 at 500 Hz, pre-load 20 N. Units are SI (see docs/node.md, "Parameters").
# Keyed '/**' so that the file reaches the node under any name and namespace
# (-r __ns:=/bolt1, launch namespace:=..., node_name:=...). Copy and edit it for your own.
/**:
  ros__parameters:
    preload: 20.0
    accel_amplitude: 750.0
    frequency: 500.0
    v_min: 1.0e-4
    m_b: 0.0096
    m_c: 0.049
    k_h: 2.025e+7
    k_i: 7.578e+4
    k_t: 2.80e+7
    c_h: 8.0e+6
    c_i: 1.80e+4
    c_t: 1.3e+8
    mu_h: 0.2
    mu_t: 0.2
    mu_hs: 0.22
    mu_ts: 0.22
    r_p: 3.17e-3
    beta: 0.05
    d_o: 1.5e-5
    g: 9.81
    dt: 1.0e-6
    excitation: sine
    excitation_rate: 20000.0
    statistics_period: 0.0
    sweep_start: 20.0
    sweep_stop: 2000.0
    sweep_rate: 1.0
    sweep_law: log
    sweep_back: false
    sweep_cycles: 0
    sweep_crossover: 0.0
    psd: '20:0.01, 80:0.04, 350:0.04, 2000:0.0025 g2/Hz'
    random_clip: 3.0
    random_seed: 0
    tones: ''
    shock_peak: 500.0
    shock_duration: 0.011
    shock_period: 0.0
    real_time_factor: 1.0
    publish_rate: 1000.0
    diagnostics_rate: 1.0
    release_period: 0.0025
    publish_clock: true
    clock_rate: 100.0
    frame_id: bolt
    input_type: accel_stamped
    input_axis: z
    input_timeout: 0.5
    input_highpass: 5.0
    status_period: 5.0
    # Transcription choices (docs/model.md):
    deflection_model: paper
    thread_slip_coefficient: mu_t
    initial_motion: rest
    lower_flank_friction: true
    # Readings of the lower flank and the head contact (docs/fidelity.md):
