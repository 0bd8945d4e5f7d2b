"""`bench --only tick` profiles a composed tick in this process: it counts the ticks it ran and
splits their wall time into the nodes' callbacks (a tool: the figures are printed, not held)."""
from __future__ import annotations

from deprover_sim.cli.bench_tick import tick_profile


def test_the_tick_profile_accounts_for_every_tick_and_names_the_callbacks():
    out = tick_profile(sim_s=4.0)                 # 200 ticks at 50 Hz: the push and lift-off
    assert out['tick_inprocess_ticks'] == 200
    assert 0.0 < out['tick_us_in_callbacks'] < out['tick_us_per_tick']
    by = out['tick_us_by_callback']
    for key in ('plant /motor/pwm', 'attitude_estimator /contact_switches', 'thermal_controller /attitude',
                'motor_driver /deployment_cmd', 'bag_recorder /imu'):
        assert by[key] > 0.0, key
    # (callbacks under 0.5 us a tick are left out of the listing, not of the total)
    assert 0.9 * out['tick_us_in_callbacks'] <= sum(by.values()) <= out['tick_us_in_callbacks'] + 1.0
