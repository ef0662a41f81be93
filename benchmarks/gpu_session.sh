#!/usr/bin/env bash
# The GPU benchmark suite: one or more jobs, run in order on one CUDA machine.
#
#   bash benchmarks/gpu_session.sh [--out DIR] JOB...      e.g.  bash benchmarks/gpu_session.sh throughput encoder
#
# Results (JSON, logs, curves) go to DIR: --out, else $OUT, else benchmarks/results/<gpu name>/. The package is
# assumed installed (pip install -e '.[cuda]'); on an offline machine, WHEELS=dir installs the wheels of dir first
# (into /tmp/site, put on PYTHONPATH; default: .whl/ where it exists). EGL for the MuJoCo-renderer baseline: any
# .deb in .gl/ is unpacked first, for images without EGL libraries. Processed objects are cached in .cache/.
# Each job runs under a time limit in seconds (T, or T_MAE, T_TRAIN, T_SYN where named; defaults 4-10 min).
#
#   throughput   physics, renders, encoder, the full pipeline and its baselines (BATCHES, PIPE_ENVS)
#   flags        before/after of an XLA flag set (VARIANT_FLAGS, default: CUDA graphs for while loops) on the
#                256-world pipeline and its stages; outputs in DIR/a (default flags) and DIR/b (variant)
#   solver       the same A/B for two solver settings (names in benchmarks/physics.py SETTINGS): BASE_SETTING
#                (default: the env default, 2 ms x 5, Newton 4 / ls 8) in DIR/a, VARIANT_SETTING (default:
#                2 x 5 ms, Newton 5 / ls 4) in DIR/b; ~9 min, or ~4 min with A_PIPE="" B_PIPE="" (physics alone).
#                BASE_SETTING=default_mjx_newton VARIANT_SETTING=default: MJX's own Newton solve against envs/newton.py's
#   encoder      ViT-S/16 fp32 / bf16 / bf16 + cuDNN, ResNet-50, the InterRep step, batch 64..4096
#   profile      physics latency by batch, and a kernel-level trace of the 256-world physics step (kernels per
#                step, device busy fraction, top kernels)
#   hlo          the same trace at 1 env step, with XLA's optimized HLO of the traced program (fusion names
#                match the trace's kernel names) as DIR/hlo.tar.gz
#   physics      solver settings (SETTINGS), object-set size, held-grasp rates
#   mae          MAE pretraining of the ViT-S/16 for MAE_MIN minutes (default 3.5): loss curve, log
#   weights      the MAE weights of the chunked runs alone (fixed_mae: MAE_WEIGHTS, pretrained where missing)
#   determinism  two MAE pretrainings of DET_STEPS (300) steps side by side with deterministic GPU ops (and the XLA
#                flags DET_FLAGS, e.g. --xla_gpu_autotune_level=0): equal weights?
#                (DET_EXPECT: an earlier mae_determinism_*.json to compare with, e.g. from another machine)
#   train        MAE pretraining, then DAPG + InterRep with those weights for TRAIN_MIN minutes (pretraining compiles
#                for ~1 min: keep T_MAE above 60 x MAE_MIN + 50, or nothing is saved); DEMOS: the demo file
#                (default .cache/demos_embedded.npz, e.g. from python -m interrep_mjx.demos.generate)
#   compare      InterRep vs MvpGlo on Allegro grasping and drawer opening, four train.py processes side by side
#                on the one GPU; run directories (less checkpoints) in DIR/compare_runs.tar.gz; the Allegro runs
#                read .cache/demos_allegro_embedded.npz (python -m interrep_mjx.demos.generate --hand allegro)
#   protocol     the paper's 14.4 M env steps (by default 141 iterations x 512 worlds x 200 steps; TRAIN_ENVS=256
#                gives 282 x 256) in resumable chunks of TRAIN_MIN minutes. The run's state lives in PROTOCOL_DIR
#                (default benchmarks/results/protocol_512w): demos.npz and run.tar.gz (config, metrics, latest
#                checkpoint). Each chunk writes the updated run.tar.gz to DIR, and
#                `python benchmarks/protocol_chunk.py DIR` takes it (with train.log, metrics, curve) into
#                PROTOCOL_DIR. On the same machine .gpu_live/ keeps the run and its compile cache between chunks
#   learning     learning A/B (benchmarks/learning.py): VARIANTS (default "default,std1") side by side for LEARN_MIN
#                minutes (default 7.5) with the shared train.py flags LEARN_FLAGS (default: the state feature, 256
#                worlds) on LEARN_DEMOS (default benchmarks/results/learning/demos.npz) and their objects
#                (LEARN_OBJECTS: a comma list instead, or "default" for the hand's own training objects);
#                DIR/learning.tar.gz holds every run's log, config, metrics, curve and latest checkpoint, with
#                summary.json and curves.png beside it. LEARN_RESUME=<an earlier learning.tar.gz> continues its
#                runs (LEARN_INIT=<one of them>: the other VARIANTS start from its checkpoint); LEARN_MEM (0.9) is
#                the GPU memory share of all runs together (less beside SYN_BG); LEARN_ITERS
#                caps every run's iterations (141 x 512 worlds x 200 steps = the paper's 14.4 M env steps); LEARN_EVAL=N
#                then evaluates every run's latest checkpoint (eval.py --episodes N --name train, T_EVAL s);
#                LEARN_MAE=1: every run's encoder is the MAE ViT of table1 (fixed_mae: MAE_WEIGHTS)
#   synthesis    batched grasp synthesis (python -m interrep_mjx.demos.synthesize) on SYN_OBJECTS (default: the
#                embedded set; SYN_NAMES: only these), SYN_CANDIDATES (64) per object x SYN_ROUNDS (4), DART noise
#                SYN_NOISE (0.01,0.05); DIR/synthesis.npz, synthesis.synthesis.json, synthesis.log. SYN_BG=1 runs it
#                beside the jobs after it on the same GPU (the script waits for it at the end)
#   table1       paper Table I (python -m interrep_mjx.experiments.table1) in resumable chunks of T1_MIN minutes
#                (default 5; with the pretraining ~9.5 min in all) on T1_OBJECTS (default .grab/: GRAB's meshes) with the train.py-side flags T1_FLAGS
#                (e.g. "--iters 60 --features interrep,proprio"). The state lives in T1_DIR (default
#                benchmarks/results/table1): demos.npz (made in the first chunk by batched synthesis where absent:
#                e.g. the 30 training objects' file of the synthesis job), demos_expert.npz (with --expert_iters)
#                and the run state of benchmarks/table1_state.py: run.tar.gz (split, calls, every finished run's
#                config, metrics and evaluations) and run_<method>.tar.gz for each unfinished run (the same with its
#                latest checkpoint and checkpoint 0, its clone). The
#                T1_TEACHER=<a learning.tar.gz>:<its run> (in every chunk): the state expert starts from that run's
#                checkpoint (table1 --teacher; with --expert_iters in T1_FLAGS). The
#                encoder is MAE_WEIGHTS (default weights/vit_s16_mae_int8.npz, int8 MAE ViT-S/16 weights at 224 px),
#                the same in every chunk; where it is missing the chunk pretrains it (fixed_mae) and returns it to
#                DIR for committing (each run's encoder.json refuses other weights; a run with no RL iteration yet
#                starts again from BC with them). ENCODER=random skips it (a chunk
#                with --expert_only in T1_FLAGS: the expert's demos alone; or --features proprio, which reads no
#                encoder, until it has finished). DIR/run*.tar.gz and DIR/table1.log go back into T1_DIR with
#                `python benchmarks/protocol_chunk.py DIR --table1`. "--parallel N" in T1_FLAGS trains and evaluates
#                N methods at once, each a process with 0.9 / N of the GPU's memory (their lines after "[method] ")
#   table1_stage the tracked table1 state alone into .gpu_live/table1 (no GPU, nothing installed): where the
#                state, the encoder weights and the packages are too large for one copy of the tree, one call
#                stages the run_*.tar.gz files and a later table1 call on the same machine, without them, continues
#   worlds       the pipeline's rate by worlds per iteration: train.py for ITERS (default 3) iterations at each of
#                WORLDS (default "1024 512") on the protocol's demos; per size DIR/train_<N>w.log, metrics_<N>w.jsonl,
#                config_<N>w.json. Iteration 1 compiles; the rest are the steady rate
set -u
jobs="throughput flags solver encoder profile hlo physics mae weights determinism train compare protocol table1 table1_stage worlds learning synthesis"
usage="usage: gpu_session.sh [--out DIR] JOB... (JOB: $jobs)"
case "${1:-}" in
  --out) [ $# -ge 2 ] || { echo "$usage"; exit 2; }; OUT=$2; shift 2 ;;
  --out=*) OUT=${1#--out=}; shift ;;
esac
[ $# -ge 1 ] || { echo "$usage"; exit 2; }
for job in "$@"; do  # check every name before running any
  [[ " $jobs " == *" $job "* ]] || { echo "unknown job $job (jobs: $jobs)"; exit 2; }
done
command -v nvidia-smi >/dev/null || { echo "gpu_session.sh: no nvidia-smi: this suite needs a CUDA GPU"; exit 2; }
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -n 1)
slug=$(printf '%s' "$gpu" | tr 'A-Z' 'a-z' | sed -e 's/^nvidia //' -e 's/[^a-z0-9]\{1,\}/_/g' -e 's/^_//' -e 's/_$//')
slug=${slug:-gpu}  # e.g. h100_80gb_hbm3
[ -n "${OUT:-}" ] || OUT=$(dirname "$0")/results/$slug
mkdir -p "$OUT" && OUT=$(cd "$OUT" && pwd) || exit 1  # absolute: some jobs run from benchmarks/
export OUT
WHEELS=${WHEELS:-}
if [ -n "$WHEELS" ]; then
  [ -d "$WHEELS" ] || { echo "gpu_session.sh: WHEELS=$WHEELS: no such folder"; exit 2; }
  WHEELS=$(cd "$WHEELS" && pwd)
fi
cd "$(dirname "$0")/.." || exit 1  # the repository root
echo "gpu_session.sh: results in $OUT"
if [ -d .gl ]; then for f in .gl/*.deb; do [ -e "$f" ] && dpkg -x "$f" / 2>/dev/null; done; ldconfig 2>/dev/null; fi
[ -z "$WHEELS" ] && [ -d .whl ] && WHEELS=$PWD/.whl
site=
if [ -n "$WHEELS" ]; then
  stamp=$(ls -l "$WHEELS"/*.whl 2>/dev/null | awk '{print $5, $NF}')  # the same wheels: installed already (a
  if [ "$stamp" != "$(cat /tmp/site/.wheels 2>/dev/null)" ]; then     # second suite beside a running one)
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site \
       "$WHEELS"/*.whl || { echo "gpu_session.sh: installing the wheels of $WHEELS failed"; exit 1; }
    printf '%s' "$stamp" > /tmp/site/.wheels
  fi
  site=/tmp/site:
fi
export PYTHONPATH=$site$PWD INTERREP_MJX_CACHE=$PWD/.cache PYTHONUNBUFFERED=1 MUJOCO_GL=egl
egl_vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json  # where NVIDIA's container images put it
[ -f "$egl_vendor" ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$egl_vendor
[ "$*" = table1_stage ] || python -c "import interrep_mjx, mujoco.mjx, jax" 2>/dev/null \
  || { echo "gpu_session.sh: interrep_mjx is not importable: pip install -e '.[cuda]' first (or WHEELS=dir)"; exit 1; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
quiet() { grep -v -i "warp"; }
mae() {
  timeout "${T_MAE:-260}" python -m interrep_mjx.vision.pretrain --bf16 --batch 256 --steps 100000 \
     --max_minutes "${MAE_MIN:-3.5}" --out /tmp/mae 2>&1 | quiet | tee "$OUT/pretrain.log"
  cp /tmp/mae_loss_curve.json /tmp/mae_loss_curve.png "$OUT/" 2>/dev/null
}
ab() {  # ab FLAGS_A FLAGS_B SETTING_A SETTING_B: the 256-world pipeline and its stages, A then B, one machine
  # (A_PIPE="" / B_PIPE="" time that side's physics stage alone, without its whole iteration: ~4 min saved)
  for v in a b; do
    if [ $v = a ]; then f=$1 st=$3 pe=${A_PIPE-256}; else f=$2 st=$4 pe=${B_PIPE-256}; fi
    mkdir -p "$OUT/$v"
    (cd benchmarks && XLA_FLAGS="$f" timeout "${T:-270}" python throughput.py --batches 256 --pipeline-envs "$pe" \
       --no-baselines --setting "$st" --out "$OUT/$v") 2>&1 | quiet | tee "$OUT/$v/throughput.log"
  done
}
MAE_WEIGHTS=${MAE_WEIGHTS:-weights/vit_s16_mae_int8.npz}
fixed_mae() {  # the MAE encoder of chunked runs (table1, LEARN_MAE=1): the file MAE_WEIGHTS, the same on every
  # machine (each run's config names its path). Where it is missing: the copy an earlier call made on this machine
  # (.gpu_live/mae_int8.npz), else pretrained now (seed 0, MAE_STEPS steps) and also written to DIR in 15 MB parts,
  # mae_int8.npz.part_NN (`cat` them into MAE_WEIGHTS and commit it with pretrain.log and mae_loss_curve.json)
  [ -f "$MAE_WEIGHTS" ] && { echo "encoder: $MAE_WEIGHTS"; return; }
  local made=.gpu_live/mae_int8.npz
  if [ ! -f "$made" ]; then
    mkdir -p .gpu_live
    timeout "${T_MAE:-300}" python -m interrep_mjx.vision.pretrain --bf16 --batch 256 --steps "${MAE_STEPS:-2500}" \
       --seed 0 --out /tmp/mae_full --compact "$made" 2>&1 | quiet | tee "$OUT/pretrain.log"
    cp /tmp/mae_full_loss_curve.json "$OUT/mae_loss_curve.json" 2>/dev/null
    [ -f "$made" ] && split -b 15M -d "$made" "$OUT/mae_int8.npz.part_"
  fi
  mkdir -p "$(dirname "$MAE_WEIGHTS")" && cp "$made" "$MAE_WEIGHTS" && echo "encoder: $MAE_WEIGHTS (pretrained here)"
}

adroit_train() {  # adroit_train ENCODER ITERS MINUTES TIMEOUT [more train.py flags]: DAPG + InterRep, 256 worlds
  # (TRAIN_ENVS, DEMOS, RUN_DIR, TRAIN_LOG, CKPT_EVERY override the defaults)
  timeout "$4" python train.py --hand adroit --num_envs "${TRAIN_ENVS:-256}" --iters "$2" --max_minutes "$3" \
     --checkpoint_every "${CKPT_EVERY:-5}" --encoder "$1" --demos "${DEMOS:-.cache/demos_embedded.npz}" --out "${RUN_DIR:-/tmp/run}" "${@:5}" \
     2>&1 | quiet | tee "${TRAIN_LOG:-$OUT/train.log}"
}
for job in "$@"; do
case $job in
throughput)
  (cd benchmarks && timeout "${T:-540}" python throughput.py --batches "${BATCHES:-8192}" \
     --pipeline-envs "${PIPE_ENVS:-80,1024}" --out "$OUT") 2>&1 | quiet | tee "$OUT/throughput.log" ;;
flags)
  ab "" "${VARIANT_FLAGS:---xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE}" \
     default default ;;
solver)
  ab "" "" "${BASE_SETTING:-default}" "${VARIANT_SETTING:-dt5ms_skip2_newton5_ls4}" ;;
encoder)
  (cd benchmarks && timeout "${T:-300}" python encoder.py --out "$OUT") 2>&1 | quiet | tee "$OUT/encoder.log" ;;
profile)
  (cd benchmarks && timeout "${T:-400}" python profile_physics.py --out "$OUT") 2>&1 | quiet | tee "$OUT/profile.log" ;;
hlo)
  (cd benchmarks && XLA_FLAGS="--xla_dump_to=/tmp/hlo --xla_dump_hlo_as_text --xla_dump_hlo_module_re=jit_run" \
     timeout "${T:-300}" python profile_physics.py --batches 256 --steps 2 --trace-steps 1 --out "$OUT") 2>&1 | quiet \
     | tee "$OUT/hlo.log"
  tar czf "$OUT/hlo.tar.gz" -C /tmp/hlo $(cd /tmp/hlo && ls | grep -e after_optimizations.txt) ;;
physics)
  (cd benchmarks && timeout "${T:-540}" python physics.py --batches 8192 \
     --settings "${SETTINGS:-stock_newton20_ls50,newton1_ls4,cg4_ls8}" --grasp-settings default,newton1_ls4 \
     --out "$OUT") 2>&1 | quiet | tee "$OUT/physics.log" ;;
mae) mae ;;
weights) fixed_mae ;;
determinism)
  XLA_FLAGS="${DET_FLAGS:-}" timeout "${T:-300}" python benchmarks/mae_determinism.py --steps "${DET_STEPS:-300}" --out "$OUT" \
     ${DET_EXPECT:+--expect "$DET_EXPECT"} 2>&1 | quiet | tee "$OUT/determinism.log" ;;
train)
  mae
  enc=/tmp/mae; [ -d /tmp/mae ] || enc=random
  adroit_train "$enc" 1000 "${TRAIN_MIN:-4.2}" "${T_TRAIN:-300}"
  cp /tmp/run/metrics.jsonl /tmp/run/config.json /tmp/run/curves.png "$OUT/" 2>/dev/null ;;
compare)
  mkdir -p /tmp/runs
  for task in allegro drawer; do
    case $task in
      allegro) args="--task grasp --hand allegro --demos .cache/demos_allegro_embedded.npz" ;;
      drawer) args="--task drawer_open --hand adroit --no-demos" ;;
    esac
    for feat in interrep mvp_glo; do
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout "${T_TRAIN:-540}" python train.py $args --feature $feat \
        --num_envs "${TRAIN_ENVS:-256}" --image_size 224 --iters 1000 --max_minutes "${TRAIN_MIN:-7.2}" \
        --checkpoint_every 5 --encoder "${ENCODER:-random}" --out /tmp/runs/${task}_$feat 2>&1 | quiet \
        > /tmp/runs/${task}_$feat.log &
    done
  done
  wait
  tail -n 4 /tmp/runs/*.log
  tar czf "$OUT/compare_runs.tar.gz" -C /tmp/runs --exclude=checkpoints . ;;
protocol)
  # On a warm machine .gpu_live/ (git-ignored) still holds the last chunk's run dir and compile
  # cache: the run continues from whichever of it and the tracked tarball has more iterations.
  pdir=${PROTOCOL_DIR:-benchmarks/results/protocol_512w}; envs=${TRAIN_ENVS:-512}
  mkdir -p .gpu_live/run
  iters() { if [ -f "$1" ]; then wc -l < "$1"; else echo 0; fi; }
  if [ -f "$pdir/run.tar.gz" ]; then
    rm -rf /tmp/carried && mkdir -p /tmp/carried && tar xzf "$pdir/run.tar.gz" -C /tmp/carried
    if [ "$(iters /tmp/carried/metrics.jsonl)" -gt "$(iters .gpu_live/run/metrics.jsonl)" ]; then
      rm -rf .gpu_live/run && mv /tmp/carried .gpu_live/run
    fi
  fi
  echo "protocol: $envs worlds, continuing from $(iters .gpu_live/run/metrics.jsonl) iterations"
  resume=(); [ -d .gpu_live/run/checkpoints ] && resume=(--resume)
  TRAIN_ENVS=$envs DEMOS=${DEMOS:-$pdir/demos.npz} RUN_DIR=$PWD/.gpu_live/run INTERREP_MJX_JAX_CACHE=$PWD/.gpu_live/jax \
     adroit_train "${ENCODER:-random}" "${ITERS:-$(( (14400000 + envs * 200 - 1) / (envs * 200) ))}" \
     "${TRAIN_MIN:-8.9}" "${T_TRAIN:-575}" "${resume[@]}"
  # the tarball holds the run less its older checkpoints: the latest one is all a resume reads
  latest=$(ls .gpu_live/run/checkpoints | grep -E '^[0-9]+$' | sort -n | tail -n 1)
  tar czf "$OUT/run.tar.gz" -C .gpu_live/run $(cd .gpu_live/run && ls | grep -v '^checkpoints$') "checkpoints/$latest" ;;
table1_stage)
  # the tracked state alone into .gpu_live/table1 (benchmarks/table1_state.py merge), for a state that reaches
  # the machine over several copies of the tree: a later table1 job there continues from it
  python3 benchmarks/table1_state.py merge --partial "${T1_DIR:-benchmarks/results/table1}" .gpu_live/table1 ;;
table1)
  # as protocol: per run, .gpu_live/table1 (a warm machine's last chunk, or a staged state) or the tracked
  # state (benchmarks/table1_state.py), whichever is further on
  tdir=${T1_DIR:-benchmarks/results/table1}; work=.gpu_live/table1
  python3 benchmarks/table1_state.py merge "$tdir" "$work" || exit 1
  enc=${ENCODER:-mae}
  if [ "$enc" = mae ]; then fixed_mae; enc=$MAE_WEIGHTS; fi
  # the demos sit where table1 makes them (<out>/demos.npz, demos_expert.npz), so that every chunk's runs name the
  # same file; a tracked one is not packed again
  tracked=""; for f in demos.npz demos_expert.npz; do
    [ -f "$tdir/$f" ] && cp "$tdir/$f" "$work/$f" && tracked+="$f,"
  done
  teacher=()
  if [ -n "${T1_TEACHER:-}" ]; then  # the same path in every chunk: the expert's config names it
    rm -rf /tmp/t1_teacher && mkdir -p /tmp/t1_teacher && tar xzf "${T1_TEACHER%:*}" -C /tmp/t1_teacher
    teacher=(--teacher "/tmp/t1_teacher/${T1_TEACHER##*:}")
  fi
  INTERREP_MJX_JAX_CACHE=$PWD/.gpu_live/jax timeout "${T:-360}" python -m interrep_mjx.experiments.table1 \
     --objects "${T1_OBJECTS:-.grab}" --encoder "$enc" --out "$work" --max_minutes "${T1_MIN:-5}" \
     "${teacher[@]}" ${T1_FLAGS:-} 2>&1 | quiet | tee "$OUT/table1.log"
  # runs that are finished and evaluated (or the expert, once its demos are made) travel without checkpoints; the
  # unfinished ones that this chunk left as tracked, or that exceed the 64 MiB a call returns, stay (kept.json)
  finished=$(python -c "from interrep_mjx.experiments.table1 import finished_runs; print(','.join(finished_runs('$work')))")
  python3 benchmarks/table1_state.py pack "$work" "$OUT" --finished "$finished" --skip "$tracked" --tracked "$tdir" ;;
learning)
  ldemos=${LEARN_DEMOS:-benchmarks/results/learning/demos.npz}
  lobjects=${LEARN_OBJECTS:-$(python3 -c "import numpy as np, sys; z = np.load(sys.argv[1]); print(','.join(sorted({str(z['object_names'][i]) for i in z['object_id']})))" "$ldemos")}
  names=(); [ "$lobjects" != default ] && names=(--object-names "$lobjects")
  resume=()
  if [ -n "${LEARN_RESUME:-}" ]; then  # a learning.tar.gz of an earlier run: its variants continue
    rm -rf /tmp/learn_prev && mkdir -p /tmp/learn_prev && tar xzf "$LEARN_RESUME" -C /tmp/learn_prev
    resume=(--resume_from /tmp/learn_prev)
    # LEARN_INIT=<a variant of it>: the variants without a checkpoint there start from that one's (an A/B from it)
    [ -n "${LEARN_INIT:-}" ] && resume+=(--init_from "/tmp/learn_prev/$LEARN_INIT")
  fi
  encoder=(); if [ -n "${LEARN_MAE:-}" ]; then fixed_mae; encoder=(--encoder "$MAE_WEIGHTS"); fi
  timeout "${T:-590}" python benchmarks/learning.py --out /tmp/learning --minutes "${LEARN_MIN:-7.5}" "${resume[@]}" \
     --mem_fraction "${LEARN_MEM:-0.9}" --grace "${LEARN_GRACE:-1.5}" \
     --variants "${VARIANTS:-default,std1}" -- ${LEARN_FLAGS:---feature state --num_envs 256 --checkpoint_every 2} \
     --demos "$ldemos" "${names[@]}" --iters "${LEARN_ITERS:-100000}" "${encoder[@]}" 2>&1 | quiet \
     | tee "$OUT/learning.log"
  cp /tmp/learning/summary.json /tmp/learning/curves.png "$OUT/" 2>/dev/null
  if [ -n "${LEARN_EVAL:-}" ]; then  # every run's latest checkpoint, deterministic, side by side on the GPU
    runs=(); for v in ${VARIANTS//,/ }; do [ -d "/tmp/learning/$v/checkpoints" ] && runs+=("/tmp/learning/$v"); done
    for r in "${runs[@]}"; do
      XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(0.9 / ${#runs[@]})") timeout "${T_EVAL:-240}" \
         python eval.py "$r" --episodes "$LEARN_EVAL" --name train 2>&1 | quiet > "$r/eval_train.log" &
    done
    wait
    for r in "${runs[@]}"; do cp "$r/eval_train.json" "$OUT/$(basename "$r")_eval_train.json" 2>/dev/null; done
  fi
  tar czf "$OUT/learning.tar.gz" -C /tmp/learning --exclude=runs . ;;
synthesis)
  syn() {
    objs=(); [ -n "${SYN_OBJECTS:-}" ] && objs=(--objects "$SYN_OBJECTS")
    [ -n "${SYN_NAMES:-}" ] && objs+=(--object-names "$SYN_NAMES")
    XLA_PYTHON_CLIENT_MEM_FRACTION=${SYN_MEM:-0.3} timeout "${T_SYN:-540}" python -m interrep_mjx.demos.synthesize \
       --out "$OUT/synthesis.npz" "${objs[@]}" --candidates "${SYN_CANDIDATES:-64}" --rounds "${SYN_ROUNDS:-4}" \
       --keep "${SYN_KEEP:-8}" --noise "${SYN_NOISE:-0.01,0.05}" 2>&1 | quiet > "$OUT/synthesis.log"
  }
  if [ -n "${SYN_BG:-}" ]; then syn & else syn; fi ;;
worlds)
  for n in ${WORLDS:-1024 512}; do
    TRAIN_ENVS=$n DEMOS=${DEMOS:-benchmarks/results/protocol_512w/demos.npz} RUN_DIR=/tmp/worlds_$n \
       TRAIN_LOG=$OUT/train_${n}w.log CKPT_EVERY=1 adroit_train random "${ITERS:-3}" "${TRAIN_MIN:-6}" "${T_TRAIN:-330}"
    cp /tmp/worlds_$n/metrics.jsonl "$OUT/metrics_${n}w.jsonl"; cp /tmp/worlds_$n/config.json "$OUT/config_${n}w.json"
  done ;;
esac
done
wait  # a background job (SYN_BG)
true
