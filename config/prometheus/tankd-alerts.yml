# Prometheus alert rules for rigs watched through tank-monitor (docs/monitoring.md).
# Load with `rule_files: [/usr/share/tankd/prometheus/tankd-alerts.yml]`; the
# unit tests are tests/monitor/tankd-alerts.test.yml (promtool test rules).
# Every alert keeps the target's labels (job, instance, and the rig label the
# scrape config gives each rig). Thresholds and why: docs/monitoring.md.
groups:
  - name: tankd
    rules:
      # The safety layer stopped the pump because the level sensor went silent.
      - alert: TankSensorTimeout
        expr: tank_safety_state{state="sensor_timeout"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: level sensor timeout, pump flow 0"

      # Any state but running commands flow 0; startup lasts one cycle, so 30 s
      # of it is a fault too.
      - alert: TankNotRunning
        # accommodation_impossible passes the law's flow (the pump at q_max): its own alert says so.
        expr: tank_safety_state{state="running"} == 0 unless on(job, instance, rig) tank_safety_state{state="accommodation_impossible"} == 1
        for: 30s
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: safety state not running for 30 s, pump flow 0"

      # The active FTC's detector (exported when telemetry carries `fault`).
      - alert: TankFaultDetected
        expr: tank_fault_detected == 1
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: actuator fault detected"

      # The diagnosis condemned the level sensor (a jump, a flatline, a rise the
      # inflow cannot explain): the state latches at flow 0 until acknowledged,
      # so this fires at once and holds until `tankctl acknowledge`.
      - alert: TankSensorFault
        expr: tank_sensor_check{verdict!="ok"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: level sensor fault ({{ $labels.verdict }}), pump flow 0 until acknowledged"

      # The pump reports a fault of its own (PumpStatus fault bits): flow 0.
      - alert: TankPumpFault
        expr: tank_safety_state{state="pump_fault"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: the pump reports a fault, pump flow 0"

      # The pump delivers less than commanded (isolated from PumpStatus); the
      # active law compensates it, alarmed. 10 s: an isolation that holds.
      - alert: TankPumpDegraded
        expr: tank_fault_class{class="pump"} == 1
        for: 10s
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: pump delivers less than commanded, compensated"

      # A leak, or a lost flow that without PumpStatus cannot be told from a
      # pump fault; compensated until an accommodation limit.
      - alert: TankLeak
        expr: tank_fault_class{class=~"leak|pump_or_leak"} == 1
        for: 10s
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: flow lost ({{ $labels.class }}), compensated"

      # A pump fault or leak whose configured reaction is stop (latched).
      - alert: TankFaultStop
        expr: tank_safety_state{state="fault_stop"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: fault isolated and its reaction is stop, pump flow 0 until acknowledged"

      # Compensating further could overfill the tank were the loss a sensor
      # error: flow 0, latched.
      - alert: TankAccommodationLimit
        expr: tank_safety_state{state="accommodation_limit"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: accommodation limit reached, pump flow 0 until acknowledged"

      # The law sits at q_max and the level still falls: the fault is bigger
      # than the pump can make up for.
      - alert: TankAccommodationImpossible
        expr: tank_safety_state{state="accommodation_impossible"} == 1
        for: 10s
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: fault beyond the pump's reach, level falling at full flow"

      # PumpStatus is required and missing or stale: flow 0 until it is back.
      - alert: TankPumpStatusMissing
        expr: tank_safety_state{state="pump_status_missing"} == 1
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: PumpStatus missing or stale, pump flow 0"

      # A few overruns happen on a loaded PC; more than 10 in 5 min means the
      # loop does not keep its period.
      - alert: TankOverrunsRising
        expr: increase(tank_loop_overruns_total[5m]) > 10
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: RT loop overruns rising ({{ $value | humanize }} in 5 min)"

      # No telemetry line for 5 s (tankd stuck, stopped, or unreachable).
      - alert: TankTelemetryStale
        expr: tank_telemetry_age_seconds > 5
        for: 10s
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.rig }}: no telemetry from tankd for over 5 s"

      # tank-monitor runs but cannot read tankd.
      - alert: TankdDown
        expr: tank_up == 0
        for: 30s
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: tankd not running (tank-monitor cannot read its telemetry)"

      # Prometheus cannot scrape tank-monitor (the scrape job must be named tank-monitor).
      - alert: TankMonitorDown
        expr: up{job="tank-monitor"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.rig }}: tank-monitor down (scrape of {{ $labels.instance }} failing)"
