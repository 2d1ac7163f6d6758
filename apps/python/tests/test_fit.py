"""Synergies fitted from numpy arrays, against numpy's own linear algebra."""

import numpy as np
import pytest

import synhand


def xu_table(root):
    path = root / "hand-plugins/xu-prosthetic/data/xu2015_table1.csv"
    lines = [l for l in path.read_text().splitlines() if l and not l.startswith("#")]
    header = lines[0].split(",")
    names = header[3:]
    rows = np.array([[float(v) for v in l.split(",")[3:]] for l in lines[1:]])
    labels = [l.split(",")[0] for l in lines[1:]]
    return names, np.deg2rad(rows), labels


def test_pca_matches_numpy_svd_on_the_xu_table(root):
    names, postures, labels = xu_table(root)
    hand = synhand.hand("xu-prosthetic")
    k = 3
    model = synhand.fit_pca(postures, names, hand, components=k, labels=labels)

    # numpy: centre on the mean, SVD of the (actuators x postures) matrix
    order = [names.index(a) for a in hand.actuator_names]
    X = postures[:, order].T
    mean = X.mean(axis=1)
    U, s, _ = np.linalg.svd(X - mean[:, None], full_matrices=False)
    U = U[:, :k]
    # synhand's sign convention: each synergy's largest-magnitude entry is positive
    for j in range(k):
        if U[np.argmax(np.abs(U[:, j])), j] < 0:
            U[:, j] *= -1
    assert np.allclose(model.mean, mean, rtol=0, atol=1e-12)
    assert np.allclose(model.singular_values, s, rtol=0, atol=1e-9)
    assert np.allclose(model.basis, U, rtol=0, atol=1e-9)
    eta = np.cumsum(s**2) / np.sum(s**2)
    assert np.allclose(model.eta, eta, rtol=0, atol=1e-9)
    # xi (Eq. 18) against numpy's projection
    R = (X - mean[:, None]) - U @ (U.T @ (X - mean[:, None]))
    xi = np.linalg.norm(R, axis=0).mean()
    assert abs(model.xi - xi) < 1e-9
    rec = model.reconstruct(postures, names, labels=labels)
    assert abs(rec["xi_rad"] - xi) < 1e-9
    assert rec["errors_rad"][0][0] == labels[0]
    # encode / decode are the projection
    z = model.encode(X[:, 0])
    assert np.allclose(z, U.T @ (X[:, 0] - mean), atol=1e-12)
    assert np.allclose(model.decode(z), mean + U @ z, atol=1e-12)
    assert np.allclose(model.synergy_matrix(z), U, atol=1e-12)


def test_degrees_and_column_order_do_not_matter(root):
    names, postures, _ = xu_table(root)
    hand = synhand.hand("xu-prosthetic")
    a = synhand.fit_pca(postures, names, hand, components=2)
    perm = np.random.default_rng(1).permutation(len(names))
    b = synhand.fit_pca(np.rad2deg(postures[:, perm]), [names[i] for i in perm], hand,
                        components=2, degrees=True)
    assert np.allclose(a.basis, b.basis, atol=1e-12)


def test_save_and_load_round_trip(tmp_path, root):
    names, postures, _ = xu_table(root)
    model = synhand.fit_pca(postures, names, "xu-prosthetic", components=2, centre="midpoint")
    path = tmp_path / "pca.json"
    model.save(path)
    back = synhand.load_model(path)
    assert back.method == "pca" and back.hand.name == model.hand.name
    z = np.array([0.3, -0.4])
    assert np.array_equal(back.decode(z), model.decode(z))
    # a config can load the saved model
    cfg = synhand.Config.parse(
        f'[source]\nhand = "xu-prosthetic"\n[synergy]\nmethod = "pca"\nmodel = "{path.name}"\n'
        '[mapping]\nmethod = "identity"\n',
        tmp_path / "from-model.toml",
    )
    pipe = synhand.Pipeline(cfg)
    lim = pipe.limits
    assert np.array_equal(pipe.step(z), np.clip(model.decode(z), lim[:, 0], lim[:, 1]))


def test_fit_errors_name_the_problem(root):
    names, postures, _ = xu_table(root)
    hand = synhand.hand("xu-prosthetic")
    with pytest.raises(synhand.SynergyError, match="not an actuator.*I_mcp"):
        synhand.fit_pca(postures, names[:-1] + ["wrist"], hand)
    with pytest.raises(synhand.SynergyError, match="no values for actuator"):
        synhand.fit_pca(postures[:, 1:], names[1:], hand)
    bad = postures.copy()
    bad[2, 3] = np.nan
    with pytest.raises(synhand.SynergyError, match="posture 2.*not a finite"):
        synhand.fit_pca(bad, names, hand)
    with pytest.raises(synhand.SynergyError, match="components = 40"):
        synhand.fit_pca(postures, names, hand, components=40)
    with pytest.raises(ValueError, match="centre"):
        synhand.fit_pca(postures, names, hand, centre="median")


def test_gplvm_fits_from_numpy(root):
    names, postures, _ = xu_table(root)
    model = synhand.fit_gplvm(postures, names, "xu-prosthetic", latent_dim=2, iterations=30)
    assert model.method == "gplvm" and model.synergy_dim == 2
    rec = model.reconstruct(postures, names)
    assert np.isfinite(rec["xi_deg"]) and rec["xi_deg"] < 20
    q = model.decode(np.zeros(2))
    assert q.shape == (model.posture_dim,) and np.all(np.isfinite(q))
