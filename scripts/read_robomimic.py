#!/usr/bin/env python3
"""Read a robomimic HDF5 file with h5py the way robomimic reads it, outside CubeDAgger's own code.

Usage: read_robomimic.py FILE.hdf5

Replays, in order, the reads robomimic's training path makes on a dataset (robomimic is not packaged
in Debian, and CI reaches no other registry; these are its steps, with h5py and numpy only):

  1. FileUtils.get_env_metadata_from_dataset: json.loads(data.attrs["env_args"]) with env_name,
     type (one of robomimic's environment types) and env_kwargs.
  2. FileUtils.get_shape_metadata_from_dataset: the first member of data, its actions' width and
     the shape of every obs/ key.
  3. SequenceDataset.load_demo_info: every member of data is a demo, sorted by int(name[5:]), each
     with a num_samples attribute; and every filter key mask/<key> decodes to demo names.
  4. SequenceDataset.load_dataset_in_memory with load_next_obs=True (robomimic's default, and what
     BCQ, CQL and IQL need): obs/<key> and next_obs/<key> for every key, and the dataset keys
     actions, rewards and dones read as float32. The states dataset (for playback) is read too.

Prints one JSON object: env_args, total, the filter keys and, per demo, its sizes and checksums
(sums of the observations, next observations, actions, rewards and dones) and whether next_obs is
the observation one step later, which the test compares with what was exported. Exits 1 with a
message on stderr at the first step robomimic would fail at.
"""
import json
import sys

import h5py
import numpy as np

# robomimic.envs.env_base.EnvType
ENV_TYPES = {1: "robosuite", 2: "gym", 3: "ig_momart"}
DATASET_KEYS = ("actions", "rewards", "dones")


def fail(message):
    print(f"read_robomimic: {message}", file=sys.stderr)
    sys.exit(1)


def env_metadata(f):
    if "data" not in f or not isinstance(f["data"], h5py.Group):
        fail("no 'data' group")
    if "env_args" not in f["data"].attrs:
        fail("data has no 'env_args' attribute")
    try:
        env_meta = json.loads(f["data"].attrs["env_args"])
    except (TypeError, ValueError) as e:
        fail(f"data.attrs['env_args'] is not JSON: {e}")
    for key in ("env_name", "type", "env_kwargs"):
        if key not in env_meta:
            fail(f"env_args has no '{key}'")
    if env_meta["type"] not in ENV_TYPES:
        fail(f"env_args type {env_meta['type']!r} is none of robomimic's environment types")
    if not isinstance(env_meta["env_kwargs"], dict):
        fail("env_args['env_kwargs'] is not a dictionary")
    return env_meta


def shape_metadata(f):
    members = list(f["data"].keys())
    if not members:
        fail("data holds no demo")
    demo = f["data"][members[0]]
    if "actions" not in demo or len(demo["actions"].shape) != 2:
        fail(f"{members[0]}/actions is missing or not 2-D")
    if "obs" not in demo or not list(demo["obs"]):
        fail(f"{members[0]}/obs is missing or empty")
    return {
        "ac_dim": int(demo["actions"].shape[1]),
        "obs_shapes": {k: list(demo["obs"][k].shape[1:]) for k in sorted(demo["obs"])},
    }


def demo_info(f):
    demos = list(f["data"].keys())
    try:
        order = np.argsort([int(name[5:]) for name in demos])
    except ValueError:
        fail(f"a member of data is not named demo_N: {demos}")
    demos = [demos[i] for i in order]
    lengths = {}
    for name in demos:
        if "num_samples" not in f["data"][name].attrs:
            fail(f"{name} has no num_samples attribute")
        lengths[name] = int(f["data"][name].attrs["num_samples"])
        if lengths[name] < 1:
            fail(f"{name} has no samples")
    masks = {}
    if "mask" in f:
        for key in f["mask"]:
            names = [elem.decode("utf-8") for elem in np.array(f["mask"][key][:])]
            for name in names:
                if name not in lengths:
                    fail(f"filter key mask/{key} names '{name}', which data does not hold")
            masks[key] = names
    return demos, lengths, masks


def load_demo(f, name, length, obs_keys):
    g = f["data"][name]
    for group in ("obs", "next_obs"):
        if group not in g:
            fail(f"{name} has no '{group}' (robomimic loads next_obs by default)")
        for k in obs_keys:
            if k not in g[group]:
                fail(f"{name}/{group} has no '{k}'")
    obs = {k: g["obs"][k][()] for k in obs_keys}
    next_obs = {k: g["next_obs"][k][()] for k in obs_keys}
    data = {}
    for k in DATASET_KEYS:
        if k not in g:
            fail(f"{name} has no '{k}'")
        data[k] = g[k][()].astype("float32")
    if "states" not in g:
        fail(f"{name} has no 'states' (robomimic's playback reads it)")
    states = g["states"][()]
    for k in obs_keys:
        if obs[k].shape[0] != length or next_obs[k].shape != obs[k].shape:
            fail(f"{name}: obs/{k} {obs[k].shape} and next_obs/{k} {next_obs[k].shape} "
                 f"disagree with num_samples {length}")
    for k in DATASET_KEYS:
        if data[k].shape[0] != length:
            fail(f"{name}/{k} has {data[k].shape[0]} rows, num_samples is {length}")
    if data["actions"].ndim != 2 or data["rewards"].shape != (length,) \
            or data["dones"].shape != (length,):
        fail(f"{name}: actions must be N x A, rewards and dones N")
    if states.ndim != 2 or states.shape[0] != length:
        fail(f"{name}/states has shape {states.shape}, expected ({length}, D)")
    return obs, next_obs, data, states


def flat(arrays, keys):
    return np.concatenate([np.asarray(arrays[k], dtype=np.float64).reshape(len(arrays[k]), -1)
                           for k in keys], axis=1)


def main(argv):
    if len(argv) != 2:
        fail("usage: read_robomimic.py FILE.hdf5")
    with h5py.File(argv[1], "r") as f:
        env_meta = env_metadata(f)
        shapes = shape_metadata(f)
        demos, lengths, masks = demo_info(f)
        if "total" not in f["data"].attrs:
            fail("data has no 'total' attribute")
        total = int(f["data"].attrs["total"])
        obs_keys = sorted(shapes["obs_shapes"])
        out = []
        for name in demos:
            obs, next_obs, data, states = load_demo(f, name, lengths[name], obs_keys)
            keys = ["state"] if "state" in obs else obs_keys
            state, next_state = flat(obs, keys), flat(next_obs, keys)
            n = lengths[name]
            out.append({
                "name": name,
                "num_samples": n,
                "state_dim": int(state.shape[1]),
                "action_dim": int(data["actions"].shape[1]),
                "states_shape": list(states.shape),
                "state_sum": float(state.sum()),
                "next_state_sum": float(next_state.sum()),
                # next_obs[t] is obs[t + 1]; the last step repeats its own observation.
                "next_is_shifted": bool(np.array_equal(next_state[:-1], state[1:])
                                        and np.array_equal(next_state[-1], state[-1])),
                "action_sum": float(np.asarray(f["data"][name]["actions"], np.float64).sum()),
                "reward_sum": float(np.asarray(f["data"][name]["rewards"], np.float64).sum()),
                "dones_sum": int(np.asarray(f["data"][name]["dones"]).sum()),
            })
        if sum(lengths.values()) != total:
            fail(f"data.attrs['total'] is {total}, the demos hold {sum(lengths.values())} samples")
    print(json.dumps({"env_args": env_meta, "total": total, "ac_dim": shapes["ac_dim"],
                      "obs_shapes": shapes["obs_shapes"], "masks": masks, "demos": out}))


if __name__ == "__main__":
    main(sys.argv)
