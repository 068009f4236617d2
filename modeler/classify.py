"""Expression classes in expression space (the paper's section 5, future work).

A deliberately simple classifier: the nearest class mean in the metric of the
expression model, ``d(e, μ)² = Σ (e_i - μ_i)² / λ_i`` (Mahalanobis under the
model's own diagonal covariance, i.e. Euclidean on ``z = e / σ``).  Its
accuracy is estimated by stratified k-fold cross-validation and reported next
to the chance level (always answering the most frequent class).

A classifier file is JSON::

    {"format": "mimic.classifier", "version": 1,
     "method": "nearest_class_mean", "metric": "sigma_normalised",
     "m": 3, "sigma": [σ_1, …], "model": "model.npz" or null,
     "classes": ["smile", …], "means": [[μ_1 … μ_m], …], "counts": [n, …],
     "cv": {"folds": 5, "accuracy": 0.93, "accuracy_sd": 0.02,
            "chance": 0.34, "n": 120}}
"""

import json
from dataclasses import dataclass, field

import numpy as np

from ._checks import read_json
from .errors import ModelerError

__all__ = [
    "ExpressionClassifier",
    "fit_classifier",
    "predict",
    "stratified_folds",
    "cross_validate",
    "classifier_to_dict",
    "classifier_from_dict",
    "read_labels",
]


@dataclass
class ExpressionClassifier:
    """Nearest class mean on ``z = e / σ``.

    Attributes
    ----------
    classes : list of str
    means : (K, m) ndarray
        Class means of ``e`` (model units).
    sigma : (m,) ndarray
        The scale of each coordinate (the model's ``σ_i``, or the data's
        standard deviation when no model is known).
    counts : (K,) ndarray
        Training samples per class.
    cv : dict
        Cross-validation results (see `cross_validate`), when computed.
    """

    classes: list
    means: np.ndarray
    sigma: np.ndarray
    counts: np.ndarray
    cv: dict = field(default_factory=dict)
    model: object = None


def _check_xy(e, labels):
    e = np.asarray(e, dtype=np.float64)
    if e.ndim != 2 or e.shape[0] == 0 or e.shape[1] == 0:
        raise ModelerError(f"e: expected (N, m) expression vectors, found {e.shape}")
    if not np.all(np.isfinite(e)):
        raise ModelerError("e: not all finite")
    labels = [str(x) for x in labels]
    if len(labels) != len(e):
        raise ModelerError(f"labels: {len(labels)} labels for {len(e)} vectors")
    return e, labels


def fit_classifier(e, labels, sigma):
    """Fit the nearest-class-mean classifier.

    Parameters
    ----------
    e : (N, m) array_like
        Expression vectors.
    labels : sequence of str, length N
    sigma : (m,) array_like
        ``σ_i > 0``.

    Returns
    -------
    ExpressionClassifier

    Examples
    --------
    >>> c = fit_classifier([[0.0], [0.2], [5.0], [5.2]], ["a", "a", "b", "b"], [1.0])
    >>> c.classes, c.means.ravel().tolist()
    (['a', 'b'], [0.1, 5.1])
    """
    e, labels = _check_xy(e, labels)
    sig = np.asarray(sigma, dtype=np.float64).reshape(-1)
    if sig.shape != (e.shape[1],) or not np.all(sig > 0):
        raise ModelerError(f"sigma: expected {e.shape[1]} values > 0")
    classes = sorted(set(labels))
    lab = np.array(labels)
    means = np.stack([e[lab == c].mean(axis=0) for c in classes])
    counts = np.array([int(np.sum(lab == c)) for c in classes])
    return ExpressionClassifier(classes, means, sig, counts)


def predict(classifier, e):
    """Class of each expression vector (nearest mean in ``e / σ``).

    Examples
    --------
    >>> c = fit_classifier([[0.0], [0.2], [5.0], [5.2]], ["a", "a", "b", "b"], [1.0])
    >>> predict(c, [[1.0], [4.0]])
    ['a', 'b']
    """
    e = np.atleast_2d(np.asarray(e, dtype=np.float64))
    if e.shape[1] != classifier.means.shape[1]:
        raise ModelerError(f"e: {e.shape[1]} coefficients, the classifier has {classifier.means.shape[1]}")
    z = e / classifier.sigma
    mu = classifier.means / classifier.sigma
    d2 = np.sum((z[:, None, :] - mu[None]) ** 2, axis=-1)
    return [classifier.classes[i] for i in np.argmin(d2, axis=1)]


def stratified_folds(labels, k=5, seed=0):
    """Fold number of every sample: each class spread evenly over k folds.

    Examples
    --------
    >>> stratified_folds(["a"] * 4 + ["b"] * 2, k=2, seed=0).tolist()
    [1, 0, 0, 1, 1, 0]
    """
    lab = np.array([str(x) for x in labels])
    rng = np.random.default_rng(seed)
    folds = np.empty(len(lab), dtype=np.int64)
    offset = 0
    for c in sorted(set(lab)):
        idx = np.flatnonzero(lab == c)
        idx = idx[rng.permutation(len(idx))]
        folds[idx] = (np.arange(len(idx)) + offset) % k
        offset += len(idx)
    return folds


def cross_validate(e, labels, sigma, k=5, seed=0):
    """Stratified k-fold accuracy of `fit_classifier`, and the chance level.

    `k` is lowered to the size of the smallest class (at least 2).

    Returns
    -------
    dict
        ``folds``, ``accuracy`` (all held-out predictions pooled),
        ``accuracy_sd`` (over folds), ``chance`` (share of the most frequent
        class), ``n``, and ``confusion`` ({true: {predicted: count}}).

    Raises
    ------
    ModelerError
        Fewer than 2 classes, or a class with fewer than 2 samples.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> e = np.vstack([rng.normal(0, 1, (20, 2)), rng.normal(6, 1, (20, 2))])
    >>> r = cross_validate(e, ["a"] * 20 + ["b"] * 20, [1.0, 1.0])
    >>> r["accuracy"], r["chance"], r["folds"]
    (1.0, 0.5, 5)
    """
    e, labels = _check_xy(e, labels)
    lab = np.array(labels)
    classes = sorted(set(labels))
    if len(classes) < 2:
        raise ModelerError(f"labels: need at least 2 classes, found {len(classes)}")
    smallest = min(int(np.sum(lab == c)) for c in classes)
    if smallest < 2:
        bad = [c for c in classes if np.sum(lab == c) < 2]
        raise ModelerError(
            f"labels: class {', '.join(repr(b) for b in bad)} has fewer than 2 "
            f"samples; cross-validation needs at least 2 per class"
        )
    k = int(max(2, min(k, smallest)))
    folds = stratified_folds(labels, k, seed)
    pred = np.empty(len(lab), dtype=object)
    accs = []
    for f in range(k):
        test = folds == f
        clf = fit_classifier(e[~test], lab[~test], sigma)
        pred[test] = predict(clf, e[test])
        accs.append(float(np.mean(pred[test] == lab[test])))
    confusion = {c: {d: int(np.sum((lab == c) & (pred == d))) for d in classes} for c in classes}
    chance = max(np.sum(lab == c) for c in classes) / len(lab)
    return {
        "folds": k,
        "accuracy": float(np.mean(pred == lab)),
        "accuracy_sd": float(np.std(accs)),
        "chance": float(chance),
        "n": int(len(lab)),
        "confusion": confusion,
    }


def classifier_to_dict(classifier):
    """The classifier as a ``mimic.classifier`` JSON object.

    Examples
    --------
    >>> c = fit_classifier([[0.0], [1.0]], ["a", "b"], [1.0])
    >>> classifier_to_dict(c)["classes"]
    ['a', 'b']
    """
    c = classifier
    return {
        "format": "mimic.classifier",
        "version": 1,
        "method": "nearest_class_mean",
        "metric": "sigma_normalised",
        "m": int(c.means.shape[1]),
        "sigma": c.sigma.tolist(),
        "model": c.model,
        "classes": list(c.classes),
        "means": c.means.tolist(),
        "counts": [int(x) for x in c.counts],
        "cv": c.cv,
    }


def classifier_from_dict(doc):
    """Read back `classifier_to_dict`'s object (checked).

    Examples
    --------
    >>> c = fit_classifier([[0.0], [1.0]], ["a", "b"], [1.0])
    >>> classifier_from_dict(classifier_to_dict(c)).classes
    ['a', 'b']
    """
    if not isinstance(doc, dict) or doc.get("format") != "mimic.classifier" or doc.get("version") != 1:
        raise ModelerError("classifier: not a mimic.classifier version 1 object")
    try:
        means = np.asarray(doc["means"], dtype=np.float64)
        sigma = np.asarray(doc["sigma"], dtype=np.float64)
        classes = [str(x) for x in doc["classes"]]
        counts = np.asarray(doc["counts"], dtype=np.int64)
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelerError(f"classifier: bad field ({exc})") from None
    if means.shape != (len(classes), sigma.shape[0]):
        raise ModelerError("classifier: means do not match classes and sigma")
    return ExpressionClassifier(classes, means, sigma, counts, dict(doc.get("cv") or {}), doc.get("model"))


def read_labels(path):
    """``{id: label}`` from a JSON object file (labels as strings).

    Keys are sample ids (sample sets, ``.pts`` stems, ``video#frame``) or,
    for a track, frame numbers.

    Examples
    --------
    >>> import os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "labels.json")
    >>> _ = open(p, "w").write('{"0": "smile", "1": "neutral"}')
    >>> read_labels(p)
    {'0': 'smile', '1': 'neutral'}
    """
    doc = read_json(path)
    if not isinstance(doc, dict) or not doc:
        raise ModelerError(f"{path}: expected a non-empty JSON object {{sample_id or frame: label}}")
    for k, v in doc.items():
        if not isinstance(v, (str, int)) or isinstance(v, bool):
            raise ModelerError(f"{path}: label of '{k}': expected a string, found {json.dumps(v)[:40]}")
    return {str(k): str(v) for k, v in doc.items()}
