"""STS-GCN architecture: shapes, reference parameter count, init, rollout, normalisation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drinklib.learn.baselines import KNNTemplate
from drinklib.learn.model import (
    ARSTSGCN,
    STSGCN,
    ModelConfig,
    OneShotSTSGCN,
    SpaceTimeGraphConv,
    build_model,
    count_parameters,
    difference_error,
    mpjpe,
)
from drinklib.learn.simlpe import dct_matrix
from drinklib.prep.dataset import toy_dataset

torch.set_num_threads(1)


def test_reference_parameter_count():
    # STS-GCN reference on Human3.6M: V=22, 10 -> 25 frames, 4 TCN layers: about 57.5k params.
    cfg = ModelConfig(
        input_frames=10,
        output_frames=25,
        n_nodes=22,
        decoder_layers=4,
        norm="batch",
        residual_output=False,
    )
    assert count_parameters(STSGCN(cfg, 25)) == 57531


def test_graph_conv_matches_explicit_sums():
    torch.manual_seed(0)
    g = SpaceTimeGraphConv(time_dim=5, n_nodes=4)
    bound = 1 / 4**0.5
    assert g.A.abs().max() <= bound and g.A.abs().max() > 0.8 * bound
    assert g.B.abs().max() <= 1 / 5**0.5
    x = torch.randn(2, 3, 5, 4)
    y = g(x)
    # time mixing per node with B, then joint mixing per frame with A
    mixed = torch.zeros_like(x)
    for v in range(4):
        mixed[:, :, :, v] = x[:, :, :, v] @ g.B[v]
    expect = torch.zeros_like(x)
    for t in range(5):
        expect[:, :, t, :] = mixed[:, :, t, :] @ g.A[t]
    torch.testing.assert_close(y, expect, rtol=1e-5, atol=1e-6)


def test_shapes_and_adjacencies():
    torch.manual_seed(0)
    ar = build_model(ModelConfig())
    assert isinstance(ar, ARSTSGCN)
    x = torch.randn(3, 3, 30, 4)
    assert ar(x).shape == (3, 3, 120, 4)
    assert ar.embed(x).shape == (3, 3, 30, 4)
    adj = ar.adjacencies()
    assert len(adj) == 4
    assert adj[0]["spatial"].shape == (30, 4, 4) and adj[0]["temporal"].shape == (4, 30, 30)
    assert len(ar.net.decoder) == 5
    one = build_model(ModelConfig(name="stsgcn-oneshot"))
    assert isinstance(one, OneShotSTSGCN) and one(x).shape == (3, 3, 120, 4)


def test_autoregressive_rollout_feeds_outputs_back():
    torch.manual_seed(0)
    ar = ARSTSGCN(ModelConfig()).eval()
    x = torch.randn(2, 3, 30, 4)
    with torch.no_grad():
        out = ar(x)
        window, manual = x, []
        for _ in range(4):
            window = ar.net(window) + window[:, :, -1:]  # residual output
            manual.append(window)
    torch.testing.assert_close(out, torch.cat(manual, dim=2))


def test_reference_mode_without_residual_output():
    torch.manual_seed(0)
    ar = ARSTSGCN(ModelConfig(norm="batch", residual_output=False)).eval()
    one = OneShotSTSGCN(
        ModelConfig(name="stsgcn-oneshot", norm="batch", residual_output=False)
    ).eval()
    x = torch.randn(2, 3, 30, 4)
    with torch.no_grad():
        first = ar.net(x)
        torch.testing.assert_close(ar(x)[:, :, :30], first)
        torch.testing.assert_close(ar(x)[:, :, 30:60], ar.net(first))
        torch.testing.assert_close(one(x), one.net(x))


def test_full_teacher_forcing_uses_true_windows():
    torch.manual_seed(0)
    ar = ARSTSGCN(ModelConfig()).eval()
    x, target = torch.randn(2, 3, 30, 4), torch.randn(2, 3, 120, 4)
    with torch.no_grad():
        out = ar(x, target=target, teacher_forcing=1.0)
        torch.testing.assert_close(
            out[:, :, 30:60], ar.net(target[:, :, :30]) + target[:, :, 29:30]
        )
        torch.testing.assert_close(
            out[:, :, 90:], ar.net(target[:, :, 60:90]) + target[:, :, 89:90]
        )


def test_generate_is_translation_equivariant_in_metres():
    torch.manual_seed(0)
    ar = ARSTSGCN(ModelConfig())
    ar.set_normalisation(0.3)
    reach = torch.randn(2, 30, 4, 3) * 0.1
    shift = torch.tensor([0.2, -0.1, 0.05])
    a, b = ar.generate(reach), ar.generate(reach + shift)
    assert a.shape == (2, 120, 4, 3)
    torch.testing.assert_close(b, a + shift, rtol=0, atol=1e-5)
    assert ar.training  # generate restores the mode


def test_scale_is_a_buffer_in_state_dict():
    ar = ARSTSGCN(ModelConfig())
    ar.set_normalisation(0.42)
    fresh = ARSTSGCN(ModelConfig())
    fresh.load_state_dict(ar.state_dict())
    assert float(fresh.scale) == pytest.approx(0.42)


def test_mpjpe_is_mean_euclidean_not_squared():
    a = torch.zeros(1, 2, 1, 3)
    b = torch.tensor([[[[3.0, 4.0, 0.0]], [[0.0, 0.0, 1.0]]]])
    assert float(mpjpe(a, b)) == pytest.approx((5.0 + 1.0) / 2)


def test_bad_config_rejected():
    with pytest.raises(ValueError, match="key 'name' is \"lstm\""):
        ModelConfig(name="lstm")
    with pytest.raises(ValueError, match="channels"):
        ModelConfig(channels=(3, 64, 2))


def test_norm_choices():
    from torch import nn

    kinds = {n: build_model(ModelConfig(norm=n)) for n in ("batch", "group", "none")}
    assert any(isinstance(m, nn.BatchNorm2d) for m in kinds["batch"].modules())
    assert any(isinstance(m, nn.GroupNorm) for m in kinds["group"].modules())
    assert not any(isinstance(m, (nn.BatchNorm2d, nn.GroupNorm)) for m in kinds["none"].modules())
    # group norm uses per-trial statistics: a trial's output does not depend on its batch mates
    torch.manual_seed(0)
    g = kinds["group"].eval()
    x = torch.randn(3, 3, 30, 4)
    with torch.no_grad():
        torch.testing.assert_close(g(x)[:1], g(x[:1]), rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="norm"):
        ModelConfig(norm="layer")


def test_generate_is_bitwise_the_eval_forward_and_sees_every_weight_change():
    torch.manual_seed(0)
    for name in ("ar-stsgcn", "stsgcn-oneshot"):
        m = build_model(ModelConfig(name=name))
        m.set_normalisation(0.3)
        reach = torch.randn(3, 30, 4, 3) * 0.1
        out = m.generate(reach)
        m.eval()
        with torch.no_grad():
            x, origin = m.to_model_space(reach)
            ref = m.to_metres(m(x), origin)
        assert torch.equal(out, ref), name
        # a weight change after generate is seen by the next call (the graph-conv operators
        # kept for inference are recomputed): in place, and by load_state_dict
        state = {k: v.clone() for k, v in m.state_dict().items()}
        with torch.no_grad():
            m.net.encoder[0].gcn.A.mul_(0.5)
            x, origin = m.to_model_space(reach)
            changed = m.to_metres(m(x), origin)
        assert torch.equal(m.generate(reach), changed) and not torch.equal(changed, out)
        m.load_state_dict(state)
        assert torch.equal(m.generate(reach), out), name
        # one sample: plain convolutions (oneDNN off inside, the flag restored after)
        one = m.generate(reach[:1])
        assert torch.backends.mkldnn.enabled
        with torch.no_grad():
            x, origin = m.to_model_space(reach[:1])
            torch.testing.assert_close(one, m.to_metres(m(x), origin), rtol=0, atol=1e-6)


def test_difference_error_velocity_and_acceleration():
    torch.manual_seed(0)
    ctx, true = torch.randn(2, 3, 30, 4), torch.randn(2, 3, 120, 4)
    for order in (1, 2):
        assert float(difference_error(true.clone(), true, ctx, order)) == 0.0
    # a constant offset c changes only the join to the input: 1 of 120 velocity frames is |c|
    # off; the acceleration sees it at the join (+c) and one frame later (-c)
    offset = torch.tensor([3.0, 4.0, 0.0]).view(1, 3, 1, 1)
    assert float(difference_error(true + offset, true, ctx, 1)) == pytest.approx(
        5.0 / 120, rel=1e-5
    )
    assert float(difference_error(true + offset, true, ctx, 2)) == pytest.approx(
        10.0 / 120, rel=1e-5
    )
    # alternating +-e jitter along x: every velocity error is 2e except the join (e)
    e = 0.01
    sign = (-1.0) ** torch.arange(120, dtype=torch.float32)
    jitter = torch.zeros_like(true)
    jitter[:, 0] = e * sign.view(1, 120, 1)
    expect = (e + 2 * e * 119) / 120
    assert float(difference_error(true + jitter, true, ctx, 1)) == pytest.approx(expect, rel=1e-4)
    assert float(difference_error(true + jitter, true, ctx, 2)) > 3.5 * e
    assert float(mpjpe(true + jitter, true, dim=1)) == pytest.approx(e, rel=1e-5)
    with pytest.raises(ValueError, match="order 3"):
        difference_error(true, true, ctx, 3)


def _bank(n=12):
    """(n, 150, 4, 3) SYNTHETIC toy trials as a float32 tensor."""
    return torch.tensor(toy_dataset(np.random.default_rng(0), 3, n // 3).joints)


@pytest.mark.parametrize("template", ["knn", "knn-scaled", "mean"])
def test_untrained_simlpe_generates_its_template_exactly(template):
    # siMLPe's output layer starts at zero, so an untrained model is its template: the same
    # numbers as the KNNTemplate / MeanTemplate baselines fitted on the bank.
    joints = _bank()
    k = 12 if template == "mean" else 4
    cfg = ModelConfig(
        name="simlpe", template=template, template_k=k, template_trials=9, dct_coefficients=16
    )
    m = build_model(cfg)
    m.set_normalisation(0.3)
    m.set_template(joints[:9, :30], joints[:9, 30:])
    base = KNNTemplate(k=min(k, 9), scaled=template == "knn-scaled").fit(
        joints[:9].double().numpy()
    )
    torch.testing.assert_close(
        m.generate(joints[9:, :30]).double(),
        torch.from_numpy(base.predict(joints[9:, :30].double().numpy())),
        rtol=0,
        atol=1e-5,
    )


def test_template_excludes_the_trial_itself_in_training():
    joints = _bank()
    m = build_model(
        ModelConfig(name="stsgcn-oneshot", template="knn", template_k=1, template_trials=12)
    )
    m.set_normalisation(0.3)
    m.set_template(joints[:, :30], joints[:, 30:])
    x, _, y = m.to_model_space(joints[:, :30], joints[:, 30:])
    own = m.template(x)  # nearest = itself: its own drink
    torch.testing.assert_close(own, y - x[:, :, -1:], rtol=0, atol=1e-6)
    others = m.template(x, exclude=torch.arange(12))
    assert not torch.allclose(others, own)
    d = torch.cdist(x.reshape(12, -1), x.reshape(12, -1)).fill_diagonal_(float("inf"))
    torch.testing.assert_close(others, (y - x[:, :, -1:])[d.argmin(dim=1)], rtol=0, atol=1e-6)


def test_dct_output_basis_removes_high_frequencies():
    c = dct_matrix(120)
    torch.testing.assert_close(c @ c.T, torch.eye(120), rtol=0, atol=1e-5)  # orthonormal
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="stsgcn-oneshot", dct_coefficients=8, residual_output=False))
    m.set_normalisation(0.3)
    out = m.generate(torch.randn(4, 30, 4, 3) * 0.1)  # (B, 120, V, 3)
    spectrum = torch.einsum("st,btvc->bsvc", c, out)
    assert spectrum[:, 8:].abs().max() < 1e-5 * spectrum[:, :8].abs().max()
    with pytest.raises(ValueError, match="one-pass models"):
        ModelConfig(name="ar-stsgcn", template="knn")
    with pytest.raises(ValueError, match="template"):
        ModelConfig(name="simlpe", template="median")


@pytest.mark.parametrize("template", ["knn", "knn-scaled"])
def test_full_texture_on_an_untrained_simlpe_is_the_nearest_demonstration(template):
    # Untrained siMLPe = its template (above); texture 1 adds the nearest drink's deviation from
    # the k-NN mean, so the drink becomes the nearest demonstration's displacement at the grasp.
    joints = _bank()
    cfg = ModelConfig(
        name="simlpe", template=template, template_k=4, template_trials=9, dct_coefficients=16
    )
    m = build_model(cfg)
    m.set_normalisation(0.3)
    m.set_template(joints[:9, :30], joints[:9, 30:])
    nearest = KNNTemplate(k=1, scaled=template == "knn-scaled").fit(joints[:9].double().numpy())
    expected = torch.from_numpy(nearest.predict(joints[9:, :30].double().numpy()))
    torch.testing.assert_close(
        m.generate(joints[9:, :30], texture=1.0).double(), expected, rtol=0, atol=1e-5
    )
    half = m.generate(joints[9:, :30], texture=0.5).double()
    torch.testing.assert_close(
        half, 0.5 * (expected + m.generate(joints[9:, :30]).double()), rtol=0, atol=1e-5
    )
    configured = build_model(ModelConfig(**{**cfg.to_dict(), "texture": 1.0}))
    configured.load_state_dict(m.state_dict())
    torch.testing.assert_close(
        configured.generate(joints[9:, :30]).double(), expected, rtol=0, atol=1e-5
    )


def test_texture_of_a_dataset_of_one_motion_is_zero_and_needs_a_template():
    one = _bank()[:1].repeat(6, 1, 1, 1)
    m = build_model(
        ModelConfig(
            name="stsgcn-oneshot", template="knn", template_k=3, template_trials=6, texture=1.0
        )
    )
    m.set_normalisation(0.3)
    m.set_template(one[:, :30], one[:, 30:])
    x, _ = m.to_model_space(one[:, :30])
    offset = m.template(x, texture=1.0) - m.template(x)
    assert offset.abs().max() < 1e-6  # float32 rounding of the mean only
    for bad in (-0.1, 1.5, True, "0.5"):
        with pytest.raises(ValueError, match="texture"):
            ModelConfig(name="stsgcn-oneshot", template="knn", texture=bad)
    with pytest.raises(ValueError, match="needs a template"):
        ModelConfig(name="stsgcn-oneshot", texture=0.5)
    plain = build_model(ModelConfig(name="stsgcn-oneshot"))
    with pytest.raises(ValueError, match="needs a template"):
        plain.generate(one[:1, :30], texture=0.5)


def test_eval_layers_skip_the_module_machinery_but_not_hooks():
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="stsgcn-oneshot"))
    m.set_normalisation(0.3)
    reach = torch.randn(2, 30, 4, 3) * 0.1
    out = m.generate(reach)
    seen = []
    conv = m.net.decoder[1].conv[0]
    handle = conv.register_forward_hook(lambda mod, inp, res: seen.append(res.shape))
    try:
        assert torch.equal(m.generate(reach), out) and len(seen) == 1
    finally:
        handle.remove()
    m.train()  # training runs every module (dropout included): different from eval
    x, _ = m.to_model_space(reach)
    assert not torch.equal(m.net(x), m.net(x))


def _reference_forward(m, reach):
    """The model run module by module (train mode with no dropout: every layer's own
    ``forward`` through the module call, torch's own cdist and quantile), oneDNN off as
    ``generate`` has it for one sample."""
    m.train()
    try:
        with torch.no_grad():
            torch.backends.mkldnn.enabled = len(reach) != 1
            x, origin = m.to_model_space(reach)
            texture = {"texture": m.config.texture} if m.config.texture else {}
            return m.to_metres(m(x, **texture), origin)
    finally:
        torch.backends.mkldnn.enabled = True
        m.eval()


@pytest.mark.parametrize("name", ["ar-stsgcn", "stsgcn-oneshot"])
def test_one_sample_eval_path_is_bitwise_the_module_forward(name):
    # generate's eval path calls the layers' kernels directly (no module machinery, the plain
    # convolution kernel, a kept half of the template distances, a sort-based median): the
    # same numbers bit for bit as the modules, for one sample and for a batch
    torch.manual_seed(1)
    joints = _bank(30)
    extra = (
        {"template": "knn-scaled", "template_k": 5, "template_trials": 27, "texture": 0.4}
        if name == "stsgcn-oneshot"
        else {}
    )
    cfg = ModelConfig(name=name, encoder_dropout=0.0, dct_coefficients=0, **extra)
    if name == "stsgcn-oneshot":
        cfg = ModelConfig(**{**cfg.to_dict(), "dct_coefficients": 16})
    m = build_model(cfg)
    m.set_normalisation(0.3)
    if cfg.template != "none":
        m.set_template(joints[:27, :30], joints[:27, 30:])
    for reach in (joints[27:28, :30], joints[28:29, :30] + 0.01, joints[27:, :30]):
        assert torch.equal(m.generate(reach), _reference_forward(m, reach)), len(reach)
    hooked = []
    prelu = m.net.decoder[2].prelu
    handle = prelu.register_forward_hook(lambda mod, inp, res: hooked.append(1))
    try:
        m.generate(joints[27:28, :30])
    finally:
        handle.remove()
    assert len(hooked) == (4 if name == "ar-stsgcn" else 1)  # once per rollout step


def test_sort_median_and_kept_bank_distances_are_torch_own_bit_for_bit():
    from drinklib.learn.model import _bank_distances, _median

    torch.manual_seed(2)
    for n in (1, 2, 3, 29, 30, 31):
        a = torch.rand(5, n, 3) * 0.4
        assert torch.equal(_median(a, 1), a.quantile(0.5, dim=1)), n
    a[0, 0, 0] = float("nan")
    assert torch.equal(_median(a, 1).isnan(), a.quantile(0.5, dim=1).isnan())
    m = build_model(
        ModelConfig(name="stsgcn-oneshot", template="knn", template_k=3, template_trials=40)
    )
    joints = torch.randn(44, 150, 4, 3) * 0.1
    m.set_normalisation(0.3)
    m.set_template(joints[:40, :30], joints[:40, 30:])
    bank = m.bank_reach
    for q in (joints[40:41, :30], joints[40:, :30], joints[:1, :30]):
        x, _ = m.to_model_space(q)
        flat = x.reshape(len(x), -1)
        with torch.inference_mode():
            assert torch.equal(_bank_distances(bank, m, flat), torch.cdist(flat, bank))
    # a new bank (in place, as set_template or load_state_dict write it) is seen
    m.set_template(joints[4:44, :30], joints[4:44, 30:])
    with torch.inference_mode():
        assert torch.equal(_bank_distances(bank, m, flat), torch.cdist(flat, m.bank_reach))
