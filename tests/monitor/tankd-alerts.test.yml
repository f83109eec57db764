# promtool test rules for config/prometheus/tankd-alerts.yml: each alert fires
# when it should and not before, nor when it should not (ctest monitor.alert_rules).
rule_files:
  - ../../config/prometheus/tankd-alerts.yml
evaluation_interval: 5s

tests:
  # Sensor timeout: fires at once, clears with the state.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="sensor_timeout"}'
        values: '0 0 1 1 0 0'
    alert_rule_test:
      - eval_time: 5s
        alertname: TankSensorTimeout
        exp_alerts: []
      - eval_time: 10s
        alertname: TankSensorTimeout
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, state: sensor_timeout}
            exp_annotations: {summary: "rig-a: level sensor timeout, pump flow 0"}
      - eval_time: 20s
        alertname: TankSensorTimeout
        exp_alerts: []

  # Not running: only after 30 s; a short excursion does not fire.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="running"}'
        values: '1 0 0 1 1 1 0 0 0 0 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 15s
        alertname: TankNotRunning
        exp_alerts: []
      - eval_time: 50s
        alertname: TankNotRunning
        exp_alerts: []
      - eval_time: 60s
        alertname: TankNotRunning
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, state: running}
            exp_annotations: {summary: "rig-a: safety state not running for 30 s, pump flow 0"}

  # Not running because accommodation is impossible: the pump runs at q_max, so TankNotRunning stays quiet.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="running"}'
        values: '1 0 0 0 0 0 0 0 0 0 0 0 0 0 0'
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="accommodation_impossible"}'
        values: '0 1 1 1 1 1 1 1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 60s
        alertname: TankNotRunning
        exp_alerts: []

  # Fault detected: while the detector says so; absent (no active FTC) is quiet.
  - interval: 5s
    input_series:
      - series: 'tank_fault_detected{job="tank-monitor",instance="rig-a:9478",rig="rig-a"}'
        values: '0 0 1 1 1 0'
      - series: 'tank_up{job="tank-monitor",instance="rig-b:9478",rig="rig-b"}'
        values: '1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 5s
        alertname: TankFaultDetected
        exp_alerts: []
      - eval_time: 15s
        alertname: TankFaultDetected
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a}
            exp_annotations: {summary: "rig-a: actuator fault detected"}
      - eval_time: 25s
        alertname: TankFaultDetected
        exp_alerts: []

  # Overruns: 10 in 5 min is tolerated, more fires; a tankd restart (counter
  # reset) is not counted as a rise.
  - interval: 1m
    input_series:
      - series: 'tank_loop_overruns_total{job="tank-monitor",instance="rig-a:9478",rig="rig-a"}'
        values: '0 2 4 6 8 10 12 14 54 94 134 0 0 0 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 5m
        alertname: TankOverrunsRising
        exp_alerts: []
      - eval_time: 7m
        alertname: TankOverrunsRising
        exp_alerts: []
      - eval_time: 10m
        alertname: TankOverrunsRising
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a}
            exp_annotations: {summary: "rig-a: RT loop overruns rising (124 in 5 min)"}
      - eval_time: 17m
        alertname: TankOverrunsRising
        exp_alerts: []

  # Telemetry stale: over 5 s for 10 s.
  - interval: 5s
    input_series:
      - series: 'tank_telemetry_age_seconds{job="tank-monitor",instance="rig-a:9478",rig="rig-a"}'
        values: '0.01 0.02 4 9 14 19 24 0.01'
    alert_rule_test:
      - eval_time: 10s
        alertname: TankTelemetryStale
        exp_alerts: []
      - eval_time: 20s
        alertname: TankTelemetryStale
        exp_alerts: []
      - eval_time: 25s
        alertname: TankTelemetryStale
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a}
            exp_annotations: {summary: "rig-a: no telemetry from tankd for over 5 s"}
      - eval_time: 35s
        alertname: TankTelemetryStale
        exp_alerts: []

  # tankd down behind a running monitor, after 30 s.
  - interval: 10s
    input_series:
      - series: 'tank_up{job="tank-monitor",instance="rig-a:9478",rig="rig-a"}'
        values: '1 1 0 0 0 0 0 1'
    alert_rule_test:
      - eval_time: 40s
        alertname: TankdDown
        exp_alerts: []
      - eval_time: 50s
        alertname: TankdDown
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a}
            exp_annotations: {summary: "rig-a: tankd not running (tank-monitor cannot read its telemetry)"}
      - eval_time: 70s
        alertname: TankdDown
        exp_alerts: []

  # The monitor itself down: Prometheus' up for the job, after 1 min; another
  # job's target being down is not ours.
  - interval: 15s
    input_series:
      - series: 'up{job="tank-monitor",instance="rig-a:9478",rig="rig-a"}'
        values: '1 0 0 0 0 0 0'
      - series: 'up{job="node",instance="pc:9100"}'
        values: '0 0 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 45s
        alertname: TankMonitorDown
        exp_alerts: []
      - eval_time: 75s
        alertname: TankMonitorDown
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a}
            exp_annotations: {summary: "rig-a: tank-monitor down (scrape of rig-a:9478 failing)"}

  # Sensor fault: fires at once for any verdict but ok, clears when acknowledged.
  - interval: 5s
    input_series:
      - series: 'tank_sensor_check{job="tank-monitor",instance="rig-a:9478",rig="rig-a",verdict="ok"}'
        values: '1 1 0 0 0 1'
      - series: 'tank_sensor_check{job="tank-monitor",instance="rig-a:9478",rig="rig-a",verdict="jump"}'
        values: '0 0 1 1 1 0'
    alert_rule_test:
      - eval_time: 5s
        alertname: TankSensorFault
        exp_alerts: []
      - eval_time: 10s
        alertname: TankSensorFault
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, verdict: jump}
            exp_annotations: {summary: "rig-a: level sensor fault (jump), pump flow 0 until acknowledged"}
      - eval_time: 25s
        alertname: TankSensorFault
        exp_alerts: []

  # The pump's own fault: at once.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="pump_fault"}'
        values: '0 1 1 0'
    alert_rule_test:
      - eval_time: 0s
        alertname: TankPumpFault
        exp_alerts: []
      - eval_time: 5s
        alertname: TankPumpFault
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, state: pump_fault}
            exp_annotations: {summary: "rig-a: the pump reports a fault, pump flow 0"}
      - eval_time: 15s
        alertname: TankPumpFault
        exp_alerts: []

  # A degraded pump: only once the class has held for 10 s.
  - interval: 5s
    input_series:
      - series: 'tank_fault_class{job="tank-monitor",instance="rig-a:9478",rig="rig-a",class="pump"}'
        values: '0 1 0 1 1 1 1'
    alert_rule_test:
      - eval_time: 10s
        alertname: TankPumpDegraded
        exp_alerts: []
      - eval_time: 20s
        alertname: TankPumpDegraded
        exp_alerts: []
      - eval_time: 25s
        alertname: TankPumpDegraded
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, class: pump}
            exp_annotations: {summary: "rig-a: pump delivers less than commanded, compensated"}

  # Leak: leak and pump_or_leak for 10 s each fire; the class none does not.
  - interval: 5s
    input_series:
      - series: 'tank_fault_class{job="tank-monitor",instance="rig-a:9478",rig="rig-a",class="leak"}'
        values: '0 1 1 1 1 0'
      - series: 'tank_fault_class{job="tank-monitor",instance="rig-a:9478",rig="rig-a",class="none"}'
        values: '1 0 0 0 0 0'
      - series: 'tank_fault_class{instance="rig-b:9478",job="tank-monitor",rig="rig-b",class="pump_or_leak"}'
        values: '0 0 1 1 1 1'
    alert_rule_test:
      - eval_time: 10s
        alertname: TankLeak
        exp_alerts: []
      - eval_time: 15s
        alertname: TankLeak
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, class: leak}
            exp_annotations: {summary: "rig-a: flow lost (leak), compensated"}
      - eval_time: 25s
        alertname: TankLeak
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-b:9478", rig: rig-b, class: pump_or_leak}
            exp_annotations: {summary: "rig-b: flow lost (pump_or_leak), compensated"}

  # Fault stop and the accommodation limit: at once, critical.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="fault_stop"}'
        values: '0 1 1'
      - series: 'tank_safety_state{instance="rig-b:9478",job="tank-monitor",rig="rig-b",state="accommodation_limit"}'
        values: '0 1 1'
    alert_rule_test:
      - eval_time: 5s
        alertname: TankFaultStop
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, state: fault_stop}
            exp_annotations: {summary: "rig-a: fault isolated and its reaction is stop, pump flow 0 until acknowledged"}
      - eval_time: 5s
        alertname: TankAccommodationLimit
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-b:9478", rig: rig-b, state: accommodation_limit}
            exp_annotations: {summary: "rig-b: accommodation limit reached, pump flow 0 until acknowledged"}

  # Accommodation impossible: after 10 s; PumpStatus missing: at once.
  - interval: 5s
    input_series:
      - series: 'tank_safety_state{job="tank-monitor",instance="rig-a:9478",rig="rig-a",state="accommodation_impossible"}'
        values: '0 1 1 1 1'
      - series: 'tank_safety_state{instance="rig-b:9478",job="tank-monitor",rig="rig-b",state="pump_status_missing"}'
        values: '0 1 1 0 0'
    alert_rule_test:
      - eval_time: 10s
        alertname: TankAccommodationImpossible
        exp_alerts: []
      - eval_time: 15s
        alertname: TankAccommodationImpossible
        exp_alerts:
          - exp_labels: {severity: warning, job: tank-monitor, instance: "rig-a:9478", rig: rig-a, state: accommodation_impossible}
            exp_annotations: {summary: "rig-a: fault beyond the pump's reach, level falling at full flow"}
      - eval_time: 5s
        alertname: TankPumpStatusMissing
        exp_alerts:
          - exp_labels: {severity: critical, job: tank-monitor, instance: "rig-b:9478", rig: rig-b, state: pump_status_missing}
            exp_annotations: {summary: "rig-b: PumpStatus missing or stale, pump flow 0"}
      - eval_time: 15s
        alertname: TankPumpStatusMissing
        exp_alerts: []
