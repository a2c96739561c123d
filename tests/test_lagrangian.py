import math

import pytest

from sb3_dsach.dsaclag.lagrangian import LagrangeMultiplier, PIDLagrangian, adam_step


@pytest.mark.parametrize("make", [lambda: LagrangeMultiplier(10.0, lr=0.1), lambda: PIDLagrangian(10.0, 0.1, 0.1, 0.1)])
def test_multiplier_rises_over_limit_then_falls_and_stays_nonnegative(make):
    lam = make()
    values = [lam.update(30.0) for _ in range(20)]  # cost 20 over the limit
    assert all(b >= a for a, b in zip(values, values[1:])) and values[-1] > 1.0
    falling = [lam.update(0.0) for _ in range(200)]  # cost 10 under the limit
    assert falling[-1] < values[-1]
    assert min(falling) >= 0.0
    assert falling[-1] == 0.0  # projected onto lambda >= 0, and it stays there
    assert lam.update(0.0) == 0.0


def test_dual_ascent_rule_is_exact():
    lam = LagrangeMultiplier(cost_limit=5.0, lr=0.5, init=1.0)
    assert lam.update(7.0) == pytest.approx(1.0 + 0.5 * 2.0)
    assert lam.update(1.0) == pytest.approx(2.0 + 0.5 * -4.0)
    assert lam.update(1.0) == 0.0


def test_pid_without_p_and_d_is_dual_ascent():
    pid, plain = PIDLagrangian(5.0, kp=0.0, ki=0.3, kd=0.0), LagrangeMultiplier(5.0, lr=0.3)
    for cost in [9.0, 2.0, 12.0, 0.0, 0.0, 6.0]:
        assert pid.update(cost) == pytest.approx(plain.update(cost))


def test_pid_derivative_reacts_to_rising_cost_only():
    pid = PIDLagrangian(100.0, kp=0.0, ki=0.0, kd=1.0, ema_alpha=1.0)
    assert pid.update(10.0) == 0.0
    assert pid.update(15.0) == pytest.approx(5.0)  # rising cost: D = 5
    assert pid.update(12.0) == 0.0  # falling cost gives no derivative push


def test_state_round_trip():
    pid = PIDLagrangian(1.0)
    for cost in [3.0, 4.0]:
        pid.update(cost)
    clone = PIDLagrangian(1.0)
    clone.load_state_dict(pid.state_dict())
    assert clone.update(2.0) == pid.update(2.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(cost_limit=math.nan), "cost_limit"),
        (dict(cost_limit=1.0, lr=0.0), "lr"),
        (dict(cost_limit=1.0, init=-1.0), "initial"),
        (dict(cost_limit=1.0, max_value=0.0), "max_value"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LagrangeMultiplier(**kwargs)


def test_bad_cost_and_gains_raise():
    with pytest.raises(ValueError, match="episode cost"):
        LagrangeMultiplier(1.0).update(math.inf)
    with pytest.raises(ValueError, match="kd"):
        PIDLagrangian(1.0, kd=-1.0)
    with pytest.raises(ValueError, match="ema_alpha"):
        PIDLagrangian(1.0, ema_alpha=0.0)


def test_adam_step_is_torch_adam():
    torch = pytest.importorskip("torch")
    x = torch.nn.Parameter(torch.tensor(0.5, dtype=torch.float64))
    opt = torch.optim.Adam([x], lr=0.01)
    value, m, v = 0.5, 0.0, 0.0
    for t, grad in enumerate([3.0, -1.0, 200.0, 0.0, -5.0], start=1):
        x.grad = torch.tensor(grad, dtype=torch.float64)
        opt.step()
        delta, m, v = adam_step(grad, m, v, t, lr=0.01)
        value += delta
        assert value == pytest.approx(x.item(), abs=1e-12)


def test_adam_multiplier_is_omnisafes_lagrange():
    """OmniSafe's Lagrange: Adam on the loss -lambda (J_c - d), then clamped to [0, upper bound]."""
    torch = pytest.importorskip("torch")
    lam_param = torch.nn.Parameter(torch.tensor(0.001, dtype=torch.float64))
    opt = torch.optim.Adam([lam_param], lr=0.05)
    ours = LagrangeMultiplier(25.0, lr=0.05, init=0.001, max_value=0.3, optimizer="adam")
    for cost in [220.0, 180.0, 30.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 26.0, 300.0, 300.0, 300.0, 300.0]:
        opt.zero_grad()
        (-lam_param * (cost - 25.0)).backward()
        opt.step()
        lam_param.data.clamp_(0.0, 0.3)
        assert ours.update(cost) == pytest.approx(lam_param.item(), abs=1e-12)


def test_adam_steps_do_not_scale_with_the_violation():
    big, small = (LagrangeMultiplier(10.0, lr=0.01, optimizer="adam") for _ in range(2))
    for _ in range(50):
        big.update(10_000.0)
        small.update(10.1)
    assert big.value == pytest.approx(small.value, rel=1e-4)
    assert big.value == pytest.approx(50 * 0.01, rel=1e-3)
    sgd = LagrangeMultiplier(10.0, lr=0.01)
    for _ in range(50):
        sgd.update(10_000.0)
    assert sgd.value == pytest.approx(50 * 0.01 * 9990.0)


def test_multiplier_pickled_before_the_optimizer_option_steps_as_sgd():
    lam = LagrangeMultiplier(5.0, lr=0.5, init=1.0)
    for name in ("optimizer", "steps", "m", "v"):  # what an older pickle lacks
        del lam.__dict__[name]
    assert lam.update(7.0) == pytest.approx(1.0 + 0.5 * 2.0)


def test_bad_optimizer_raises():
    with pytest.raises(ValueError, match="optimizer"):
        LagrangeMultiplier(1.0, optimizer="newton")
