#!/usr/bin/python3
"""Independent NumPy/SciPy references for the metrics tests.

The functions below mirror the published code's loops literally (the broadcast
kernels, the per-frame /T accumulation, the running maximum, the per-class
lists), so the C++ library is checked against the reference formulas rather
than against a re-derivation of them:

  dsag   skelemoa/dsag metrics/mmd.py (rkhs_mmd, calculate_mmd, mmd_function)
  sagcn  SA-GCN util/evaluation.py, NumPy path of class MMD and calculate_mmd
  fid    mseitzer/pytorch-fid calculate_frechet_distance (scipy.linalg.sqrtm)
  a2m    EricGuo5513/action-to-motion calculate_diversity_multimodality, with
         np.random's global legacy stream and torch.dist -> np.linalg.norm

Inputs are raw little-endian float64 / int64 files written by the tests; the
result is one JSON object on stdout.
"""
import argparse
import json
import sys

import numpy as np
from scipy import linalg


def load(path, shape, dtype="<f8"):
    return np.fromfile(path, dtype=dtype).reshape(shape)


# --- skelemoa/dsag metrics/mmd.py -------------------------------------------


def dsag_rkhs_mmd(samples_1, samples_2, bandwidth):
    m, dim = np.shape(samples_1)
    n, _ = np.shape(samples_2)

    def rbf_kernel(z_1, z_2, bandwidth):
        z_1_expand = np.expand_dims(z_1, axis=1)
        dist_square = np.sum((z_1_expand - z_2) ** 2, axis=-1)
        kernel_matrix = np.exp(-dist_square / bandwidth)
        return kernel_matrix

    kxx = rbf_kernel(samples_1, samples_1, bandwidth)
    kyy = rbf_kernel(samples_2, samples_2, bandwidth)
    kxy = rbf_kernel(samples_1, samples_2, bandwidth)
    hxy = kxx + kyy - 2 * kxy
    return np.mean(hxy)


def dsag_calculate_mmd(sequence_1, sequence_2, bandwidth, mode="MMDA"):
    _, seq_len, dim = np.shape(sequence_1)
    result = 0.0
    if mode == "MMDA":
        for frames in range(seq_len):
            result += dsag_rkhs_mmd(sequence_1[:, frames, :], sequence_2[:, frames, :],
                                    bandwidth) / seq_len
    elif mode == "MMDS":
        flat_seq_1 = np.reshape(sequence_1, (-1, dim * seq_len))
        flat_seq_2 = np.reshape(sequence_2, (-1, dim * seq_len))
        result = dsag_rkhs_mmd(flat_seq_1, flat_seq_2, bandwidth)
    else:
        raise Exception("undefined mode")
    return result


def dsag_mmd_function(gen, real, y, mode="MMDA"):
    new_r = 0
    result_list = []
    for j in range(-4, 10):
        new_new_r = dsag_calculate_mmd(gen, real, 10 ** j, mode=mode)
        if new_new_r > new_r:
            new_r = new_new_r
        result_list.append(new_r)
    result = np.mean(result_list)
    return result


# --- SA-GCN util/evaluation.py (NumPy path) -----------------------------------


class SagcnMMD:
    def __init__(self, mode):
        self.mode = mode  # 'avg' (MMD-A) or 'joint' (MMD-S)

    def rkhs_mmd(self, samples_1, samples_2, bandwidth):
        m, dim = np.shape(samples_1)
        n, _ = np.shape(samples_2)

        def rbf_kernel(z_1, z_2, bandwidth):
            z_1_expand = np.expand_dims(z_1, axis=1)
            dist_square = np.sum((z_1_expand - z_2) ** 2, axis=-1)
            kernel_matrix = np.exp(-dist_square / bandwidth)
            return kernel_matrix

        kxx = rbf_kernel(samples_1, samples_1, bandwidth)
        kyy = rbf_kernel(samples_2, samples_2, bandwidth)
        kxy = rbf_kernel(samples_1, samples_2, bandwidth)
        hxy = kxx + kyy - 2 * kxy
        mmd_ = np.sqrt(np.sum(hxy - np.diag(np.diag(hxy))) / (m * (m - 1)))
        return mmd_

    def compute_sequence_mmd(self, sequence_1, sequence_2, bandwidth):
        _, seq_len, dim = np.shape(sequence_1)
        result = 0.0
        if self.mode == "avg":
            for frames in range(seq_len):
                result += self.rkhs_mmd(sequence_1[:, frames, :], sequence_2[:, frames, :],
                                        bandwidth) / seq_len
        elif self.mode == "joint":
            flat_seq_1 = np.reshape(sequence_1, (-1, dim * seq_len))
            flat_seq_2 = np.reshape(sequence_2, (-1, dim * seq_len))
            result = self.rkhs_mmd(flat_seq_1, flat_seq_2, bandwidth)
        else:
            raise Exception("undefined mode")
        return result


def sagcn_calculate_mmd(gen, real, label, mode):
    class_num = np.shape(label)[-1]
    gen_data_list = [[] for i in range(class_num)]
    real_data_list = [[] for j in range(class_num)]
    compute_mmd = SagcnMMD(mode)
    for i in range(len(gen)):
        cl = np.argmax(label[i])
        if len(gen_data_list[cl]) < 2000:
            gen_data_list[cl].append(gen[i])
            real_data_list[cl].append(real[i])
    result_list = []
    for i in range(class_num):
        new_r = 0
        new_gen = np.asarray(gen_data_list[i])
        new_real = np.asarray(real_data_list[i])
        for j in range(-4, 10):
            new_new_r = compute_mmd.compute_sequence_mmd(new_gen, new_real, 10 ** j)
            if new_new_r > new_r:
                new_r = new_new_r
        result_list.append(new_r)
    result = np.mean(result_list)
    return result, result_list


def nan_to_none(values):
    return [None if not np.isfinite(v) else float(v) for v in values]


def run_mmd(args):
    x = load(args.x, args.shape)
    y = load(args.y, args.shape)
    out = {}
    with np.errstate(invalid="ignore"):
        if args.variant == "dsag":
            out["curve_a"] = [float(dsag_calculate_mmd(x, y, 10 ** j, "MMDA"))
                              for j in range(-4, 10)]
            out["curve_s"] = [float(dsag_calculate_mmd(x, y, 10 ** j, "MMDS"))
                              for j in range(-4, 10)]
            out["mmd_a"] = float(dsag_mmd_function(x, y, None, "MMDA"))
            out["mmd_s"] = float(dsag_mmd_function(x, y, None, "MMDS"))
        else:
            if args.labels:
                labels = np.fromfile(args.labels, dtype="<i8")
            else:
                labels = np.zeros(len(x), dtype=np.int64)
            one_hot = np.zeros((labels.size, labels.max() + 1))
            one_hot[np.arange(labels.size), labels] = 1
            if not args.labels:
                out["curve_a"] = nan_to_none([SagcnMMD("avg").compute_sequence_mmd(x, y, 10 ** j)
                                              for j in range(-4, 10)])
                out["curve_s"] = nan_to_none(
                    [SagcnMMD("joint").compute_sequence_mmd(x, y, 10 ** j)
                     for j in range(-4, 10)])
            # The reference is called as calculate_mmd(generated, real, labels).
            out["mmd_a"], per_a = sagcn_calculate_mmd(y, x, one_hot, "avg")
            out["mmd_s"], per_s = sagcn_calculate_mmd(y, x, one_hot, "joint")
            out["mmd_a"] = float(out["mmd_a"])
            out["mmd_s"] = float(out["mmd_s"])
            out["classes_a"] = [float(v) for v in per_a]
            out["classes_s"] = [float(v) for v in per_s]
    return out


# --- mseitzer/pytorch-fid -----------------------------------------------------


def calculate_frechet_distance(mu1, sigma1, mu2, sigma2, eps=1e-6):
    mu1 = np.atleast_1d(mu1)
    mu2 = np.atleast_1d(mu2)
    sigma1 = np.atleast_2d(sigma1)
    sigma2 = np.atleast_2d(sigma2)
    diff = mu1 - mu2
    retry = False
    covmean, _ = linalg.sqrtm(sigma1.dot(sigma2), disp=False)
    if not np.isfinite(covmean).all():
        retry = True
        offset = np.eye(sigma1.shape[0]) * eps
        covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))
    if np.iscomplexobj(covmean):
        if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
            m = np.max(np.abs(covmean.imag))
            raise ValueError("Imaginary component {}".format(m))
        covmean = covmean.real
    tr_covmean = np.trace(covmean)
    return (diff.dot(diff) + np.trace(sigma1) + np.trace(sigma2) - 2 * tr_covmean), retry


def run_fid(args):
    x = load(args.x, args.shape)
    y = load(args.y, args.shape_y or args.shape)
    mu1, sigma1 = np.mean(x, axis=0), np.cov(x, rowvar=False)
    mu2, sigma2 = np.mean(y, axis=0), np.cov(y, rowvar=False)
    fid, retry = calculate_frechet_distance(mu1, sigma1, mu2, sigma2)
    # A second, independent route: the spectrum of the non-symmetric product.
    eig = linalg.eigvals(sigma1.dot(sigma2))
    tr = np.sum(np.sqrt(np.clip(eig.real, 0, None)))
    diff = mu1 - mu2
    fid_eig = diff.dot(diff) + np.trace(sigma1) + np.trace(sigma2) - 2 * tr
    return {"fid_sqrtm": float(fid), "sqrtm_retry": retry, "fid_eigvals": float(fid_eig),
            "mu_real": mu1.tolist(), "sigma_real_trace": float(np.trace(sigma1))}


# --- RandomState stream and action-to-motion diversity ----------------------------


def run_randint(args):
    out = {}
    for high in (int(h) for h in args.high.split(",")):
        array = np.random.RandomState(args.seed).randint(0, high, args.count).tolist()
        state = np.random.RandomState(args.seed)
        scalar = [int(state.randint(0, high)) for _ in range(args.count)]
        out[str(high)] = {"array": array, "scalar": scalar}
    return out


def calculate_diversity_multimodality(activations, labels, num_labels, diversity_times,
                                      multimodality_times):
    num_motions = len(labels)

    diversity = 0
    first_indices = np.random.randint(0, num_motions, diversity_times)
    second_indices = np.random.randint(0, num_motions, diversity_times)
    for first_idx, second_idx in zip(first_indices, second_indices):
        diversity += np.linalg.norm(activations[first_idx, :] - activations[second_idx, :])
    diversity /= diversity_times

    multimodality = 0
    labal_quotas = np.repeat(multimodality_times, num_labels)
    while np.any(labal_quotas > 0):
        first_idx = np.random.randint(0, num_motions)
        first_label = labels[first_idx]
        if not labal_quotas[first_label]:
            continue

        second_idx = np.random.randint(0, num_motions)
        second_label = labels[second_idx]
        while first_label != second_label:
            second_idx = np.random.randint(0, num_motions)
            second_label = labels[second_idx]

        labal_quotas[first_label] -= 1

        first_activation = activations[first_idx, :]
        second_activation = activations[second_idx, :]
        multimodality += np.linalg.norm(first_activation - second_activation)

    multimodality /= (multimodality_times * num_labels)
    return diversity, multimodality


def run_diversity(args):
    features = load(args.x, args.shape)
    labels = np.fromfile(args.labels, dtype="<i8")
    np.random.seed(args.seed)
    diversity, multimodality = calculate_diversity_multimodality(
        features, labels, args.num_labels, args.diversity_pairs, args.multimodality_pairs)
    return {"diversity": float(diversity), "multimodality": float(multimodality)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("command", choices=["mmd", "fid", "randint", "diversity"])
    parser.add_argument("--x")
    parser.add_argument("--y")
    parser.add_argument("--shape", type=lambda s: tuple(int(v) for v in s.split(",")))
    parser.add_argument("--shape-y", type=lambda s: tuple(int(v) for v in s.split(",")))
    parser.add_argument("--labels")
    parser.add_argument("--variant", default="dsag")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--high", help="comma-separated exclusive upper bounds")
    parser.add_argument("--count", type=int)
    parser.add_argument("--num-labels", type=int)
    parser.add_argument("--diversity-pairs", type=int, default=200)
    parser.add_argument("--multimodality-pairs", type=int, default=20)
    args = parser.parse_args()
    run = {"mmd": run_mmd, "fid": run_fid, "randint": run_randint,
           "diversity": run_diversity}[args.command]
    json.dump(run(args), sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
