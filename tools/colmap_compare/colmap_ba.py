#!/usr/bin/env python3
"""COLMAP's bundle adjuster (pycolmap, Ceres SPARSE_SCHUR) on a syncal block project.

By-hand harness for issue 14 (not part of CI); `run.sh` runs it right after `syncal adjust`
on the same project and prints both. It reads the project's own files — no syncal output:

* cameras from `project.toml` (c, principal point, format, pixel size → a PINHOLE camera in
  pixels; distortion must be zero, as in the simulated blocks);
* starting poses and their priors from `eo_observations.csv` (what `syncal simulate` writes
  beside the project: the control as an EO table, σ's included);
* GCPs from `points.csv` at their surveyed coordinates; tie points started by the same
  least-squares ray intersection syncal uses;
* image measurements from `image_points.csv` (photo coordinates in mm, y up → pixels, y down).

What COLMAP can and cannot express, and what was chosen:
* Pose priors: COLMAP's are on the projection centre only (3 × 3 covariance). The attitude
  priors of the EO table have no COLMAP counterpart, so they are left out; each image keeps
  its 6-parameter pose block, so the reduced camera system has syncal's size.
* GCPs: COLMAP has no point prior, so GCPs are held constant (`add_constant_point`) —
  175 of ~470,000 points.
* Weights: COLMAP's reprojection residual is in pixels with unit weight, so the prior
  covariances are divided by σ_image² (px²) to keep syncal's relative weights.
* Loss: trivial (plain least squares, as syncal with snooping off).
"""

import csv
import math
import os
import resource
import sys
import tempfile
import time
import tomllib

import numpy as np
import pycolmap
from pycolmap import pyceres


def rot_omega_phi_kappa(o, p, k):
    """R = R1(ω) R2(φ) R3(κ), camera → mapping frame (syncal's convention)."""
    co, so, cp, sp, ck, sk = math.cos(o), math.sin(o), math.cos(p), math.sin(p), math.cos(k), math.sin(k)
    r1 = np.array([[1, 0, 0], [0, co, -so], [0, so, co]])
    r2 = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    r3 = np.array([[ck, -sk, 0], [sk, ck, 0], [0, 0, 1]])
    return r1 @ r2 @ r3


def read_rows(path):
    with open(path, newline="") as f:
        lines = (l for l in f if not l.startswith("#"))
        yield from csv.DictReader(lines)


def main():
    project_path = sys.argv[1]
    threads = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    root = os.path.dirname(os.path.abspath(project_path))
    t_start = time.perf_counter()
    with open(project_path, "rb") as f:
        project = tomllib.load(f)
    cams = {c["id"]: c for c in project["cameras"]}
    sigma_img_mm = project["sigmas"]["image_mm"][0]

    # Cameras.
    cam_ids, cam_px = {}, {}
    for n, (cid, c) in enumerate(cams.items(), start=1):
        for k in ("k1_per_mm2", "k2_per_mm4", "p1_per_mm", "p2_per_mm"):
            if c.get(k, 0.0) != 0.0:
                sys.exit(f"camera {cid}: distortion is not supported by this harness")
        pix = c["pixel_mm"]
        w, h = round(c["format_x_mm"] / pix), round(c["format_y_mm"] / pix)
        f = c["c_mm"] / pix
        cx = w / 2 + c["x0_mm"] / pix
        cy = h / 2 - c["y0_mm"] / pix
        cam_ids[cid] = n
        cam_px[cid] = (pix, cx, cy, f, w, h)
    sigma_px = sigma_img_mm / next(iter(cam_px.values()))[0]

    images = list(read_rows(os.path.join(root, project["files"]["images"])))
    image_index = {r["image_id"]: i for i, r in enumerate(images)}
    eo = {r["image_id"]: r for r in read_rows(os.path.join(root, "eo_observations.csv"))}
    centres = np.zeros((len(images), 3))
    rots = np.zeros((len(images), 3, 3))
    prior_sd = np.zeros((len(images), 3))
    for i, im in enumerate(images):
        r = eo[im["image_id"]]
        centres[i] = [float(r["x_m"]), float(r["y_m"]), float(r["z_m"])]
        rots[i] = rot_omega_phi_kappa(*(math.radians(float(r[k])) for k in ("omega_deg", "phi_deg", "kappa_deg")))
        prior_sd[i] = [float(r["sigma_x_m"]), float(r["sigma_y_m"]), float(r["sigma_z_m"])]

    points = list(read_rows(os.path.join(root, project["files"]["points"])))
    point_index = {r["point_id"]: k for k, r in enumerate(points)}
    obs_img, obs_pt, obs_xy = [], [], []
    for r in read_rows(os.path.join(root, project["files"]["image_points"])):
        obs_img.append(image_index[r["image_id"]])
        obs_pt.append(point_index[r["point_id"]])
        obs_xy.append((float(r["x_mm"]), float(r["y_mm"])))
    obs_img = np.array(obs_img)
    obs_pt = np.array(obs_pt)
    obs_xy = np.array(obs_xy)
    cam_of = [images[i]["camera_id"] for i in range(len(images))]
    c_mm = np.array([cams[cam_of[i]]["c_mm"] for i in range(len(images))])
    x0 = np.array([cams[cam_of[i]]["x0_mm"] for i in range(len(images))])
    y0 = np.array([cams[cam_of[i]]["y0_mm"] for i in range(len(images))])

    # Tie points: least-squares intersection of the rays (as syncal's start).
    d = np.stack([obs_xy[:, 0] - x0[obs_img], obs_xy[:, 1] - y0[obs_img], -c_mm[obs_img]], axis=1)
    d = np.einsum("nij,nj->ni", rots[obs_img], d)
    d /= np.linalg.norm(d, axis=1)[:, None]
    p = np.eye(3)[None, :, :] - d[:, :, None] * d[:, None, :]
    a = np.zeros((len(points), 3, 3))
    b = np.zeros((len(points), 3))
    np.add.at(a, obs_pt, p)
    np.add.at(b, obs_pt, np.einsum("nij,nj->ni", p, centres[obs_img]))
    xyz = np.linalg.solve(a, b[:, :, None])[:, :, 0]
    is_gcp = np.array([r["kind"] == "gcp" and r["e_m"] != "" for r in points])
    for k in np.nonzero(is_gcp)[0]:
        xyz[k] = [float(points[k]["e_m"]), float(points[k]["n_m"]), float(points[k]["u_m"])]

    # A COLMAP text model: camera frame x right, y down, z forward = syncal's (x, −y, −z).
    flip = np.diag([1.0, -1.0, -1.0])
    model = tempfile.mkdtemp(prefix="colmap_compare_")
    with open(os.path.join(model, "cameras.txt"), "w") as f:
        for cid, n in cam_ids.items():
            _, cx, cy, fpx, w, h = cam_px[cid]
            f.write(f"{n} PINHOLE {w} {h} {fpx:.17g} {fpx:.17g} {cx:.17g} {cy:.17g}\n")
    order = np.argsort(obs_img, kind="stable")
    starts = np.searchsorted(obs_img[order], np.arange(len(images) + 1))
    point2d_idx = np.empty(len(obs_img), dtype=np.int64)
    with open(os.path.join(model, "images.txt"), "w") as f:
        for i, im in enumerate(images):
            r_cw = flip @ rots[i].T
            t = -r_cw @ centres[i]
            q = pycolmap.Rotation3d(r_cw).quat  # x, y, z, w
            cid = cam_ids[cam_of[i]]
            pix, cx, cy = cam_px[cam_of[i]][:3]
            f.write(f"{i + 1} {q[3]:.17g} {q[0]:.17g} {q[1]:.17g} {q[2]:.17g} {t[0]:.17g} {t[1]:.17g} {t[2]:.17g} {cid} {im['image_id']}\n")
            rows = order[starts[i]:starts[i + 1]]
            point2d_idx[rows] = np.arange(len(rows))
            u = cx + obs_xy[rows, 0] / pix
            v = cy - obs_xy[rows, 1] / pix
            f.write(" ".join(f"{uu:.17g} {vv:.17g} {obs_pt[k] + 1}" for uu, vv, k in zip(u, v, rows)) + "\n")
    porder = np.argsort(obs_pt, kind="stable")
    pstarts = np.searchsorted(obs_pt[porder], np.arange(len(points) + 1))
    with open(os.path.join(model, "points3D.txt"), "w") as f:
        for k in range(len(points)):
            rows = porder[pstarts[k]:pstarts[k + 1]]
            track = " ".join(f"{obs_img[j] + 1} {point2d_idx[j]}" for j in rows)
            x = xyz[k]
            f.write(f"{k + 1} {x[0]:.17g} {x[1]:.17g} {x[2]:.17g} 128 128 128 0 {track}\n")
    rec = pycolmap.Reconstruction(model)
    t_loaded = time.perf_counter()

    # Pose priors (centre) and the BA configuration.
    priors = []
    for i in range(len(images)):
        image = rec.image(i + 1)
        cov = np.diag((prior_sd[i] / sigma_px) ** 2)
        priors.append(pycolmap.PosePrior(
            corr_data_id=image.data_id, position=centres[i], position_covariance=cov,
            coordinate_system=pycolmap.PosePriorCoordinateSystem.CARTESIAN))
    config = pycolmap.BundleAdjustmentConfig()
    for i in range(len(images)):
        config.add_image(i + 1)
    for k in np.nonzero(is_gcp)[0]:
        config.add_constant_point(int(k) + 1)
    for cid in cam_ids.values():
        config.set_constant_cam_intrinsics(cid)
    options = pycolmap.BundleAdjustmentOptions()
    options.refine_focal_length = False
    options.refine_principal_point = False
    options.refine_extra_params = False
    options.ceres.auto_select_solver_type = False
    options.ceres.loss_function_type = pycolmap.LossFunctionType.TRIVIAL
    so = options.ceres.solver_options
    so.linear_solver_type = pyceres.LinearSolverType.SPARSE_SCHUR
    so.num_threads = threads
    so.max_num_iterations = 100
    so.minimizer_progress_to_stdout = False
    prior_options = pycolmap.PosePriorBundleAdjustmentOptions()
    adjuster = pycolmap.create_pose_prior_ceres_bundle_adjuster(options, prior_options, config, priors, rec)
    t_setup = time.perf_counter()
    summary = adjuster.solve()
    t_solved = time.perf_counter()
    s = summary.ceres_summary
    iterations = s.num_successful_steps + s.num_unsuccessful_steps
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2

    centre_err = [np.linalg.norm(rec.image(i + 1).projection_center() - centres[i]) for i in range(len(images))]
    print(f"pycolmap {pycolmap.__version__} (COLMAP {pycolmap.COLMAP_version if hasattr(pycolmap, 'COLMAP_version') else '?'}, "
          f"Ceres in the wheel), {s.linear_solver_type_used}, {s.num_threads_used} threads, "
          f"sparse library {s.sparse_linear_algebra_library_type}")
    print(f"block: {len(images)} images, {len(obs_img)} observations, {len(points)} points "
          f"({int(is_gcp.sum())} GCPs held), {s.num_residuals} residuals, {s.num_parameters} parameters")
    print(f"read + model + load {t_loaded - t_start:.1f} s; adjuster set-up {t_setup - t_loaded:.1f} s")
    print(f"solve {t_solved - t_setup:.2f} s wall; Ceres total {s.total_time_in_seconds:.2f} s "
          f"(preprocessor {s.preprocessor_time_in_seconds:.2f}, minimizer {s.minimizer_time_in_seconds:.2f}, "
          f"linear solver {s.linear_solver_time_in_seconds:.2f}, residuals {s.residual_evaluation_time_in_seconds:.2f}, "
          f"jacobians {s.jacobian_evaluation_time_in_seconds:.2f})")
    print(f"iterations {iterations} ({s.num_successful_steps} successful), "
          f"mean iteration {s.minimizer_time_in_seconds / max(iterations, 1):.2f} s; "
          f"cost {s.initial_cost:.6g} -> {s.final_cost:.6g}; {s.termination_type}")
    print(f"largest centre move from the prior {max(centre_err):.3f} m; peak RSS {rss_gb:.2f} GB")


if __name__ == "__main__":
    main()
