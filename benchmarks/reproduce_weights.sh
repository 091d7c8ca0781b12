#!/usr/bin/env bash
# Rebuild every bundled weights file from `structedit synth`, replaying the recorded training runs.
#
#   bash benchmarks/reproduce_weights.sh                  # DATA=data/synth RUNS=runs/reproduce OUT=runs/reproduce/weights
#   DRY_RUN=1 bash benchmarks/reproduce_weights.sh        # print the commands only
#   STAGES="structedit segmenter" bash benchmarks/reproduce_weights.sh   # a subset (imaging needs structurenet)
#   SHAPEASSEMBLY=../shared/data/shapeassembly REAL=data/real REAL_PARTNET=data/real_partnet STAGES=real bash benchmarks/reproduce_weights.sh
#
# The commands are those of benchmarks/RESULTS.md ("Bundled weights" sections, the segmenter
# sections "fine-tuned at twice every size", "with local geometry", "covered surface left out",
# and the imaging stages), with the data folder, the run folders and the outputs as variables. A
# run that was stopped by hand and resumed with another --steps is replayed with --stop-after at
# the step where it was stopped, because the cosine schedule of a resumed run re-targets its end
# (`structedit train` docstring). The outputs go to $OUT/<package>/weights/, never over the
# bundled files; compare them with `structedit info` and `structedit evaluate`.
#
# The files it writes follow the recorded data, seeds, steps and schedules but are NOT bit-identical
# to the bundled ones, for reasons no command can undo:
# - the first StructEdit/StructureNet stages (up to steps 400/400/800/3300) ran with torch's
#   recursive CosineAnnealingLR, whose re-targeting on resume differs slightly from today's closed
#   form (their checkpoints were then patched by one line to resume under the closed form);
# - every segmenter stage ends on a time budget (--minutes), and its schedule follows the larger of
#   the step share and the elapsed-time share, so it depends on the machine's speed and load;
# - the segmenter stages before "seg_cov" were trained on clouds that still held the surface one
#   part covers on another; today's sampler leaves it out (segmentation.train has no switch back).
# The image encoder's second stage ended on --max-minutes at step 2902 and is replayed with
# --stop-after 2902 (its schedule depends on the step only, so the replay follows it exactly).
#
# The "real" stage imports the real PartNet chairs from their ShapeAssembly programs (in the
# segmenter's vocabulary) and the tables and storage furniture (in PartNet's), and trains three
# models per category (StructEdit VAE on k-NN geo pairs, StructureNet AE and VAE), each 2400 steps
# of 32 (the same budget) with the default step schedule, and an image encoder for the tables. It also
# fine-tunes the segmenter stage's chair segmenter on the real chairs mixed with the synthetic shapes: the
# bundled segmenter.pt and its recogniser come from this stage (the segmenter stage alone writes neither).
#
# The "furniture" stage imports all three categories in PartNet's vocabulary and trains the furniture
# segmenter on them (95 minutes of time budget), then 95 minutes more on them mixed with furniture-world
# meshes (`structedit synth --family furniture --sources 1000 --seed 2`), then fits its recogniser.
#
# Time on the 2-core CPU machine that made the bundled files: about 12 hours in all (StructEdit VAE
# ~1.5 h, the other three ~1.5 h together, the segmenter ~7.7 h of time budgets, imaging ~0.7 h),
# and about 2 hours of one core per category for the real stage.
set -euo pipefail

DATA=${DATA:-data/synth}
RUNS=${RUNS:-runs/reproduce}
OUT=${OUT:-$RUNS/weights}
SHAPEASSEMBLY=${SHAPEASSEMBLY:-../shared/data/shapeassembly}
REAL=${REAL:-data/real}
REAL_PARTNET=${REAL_PARTNET:-data/real_partnet}
STAGES=${STAGES:-"synth structedit structurenet segmenter imaging real furniture"}
SE=$OUT/structedit/weights
SEG=$OUT/segmentation/weights
IMG=$OUT/imaging/weights

run() {
    echo "+ $*"
    if [ -z "${DRY_RUN:-}" ]; then "$@"; fi
}

wants() { [[ " $STAGES " == *" $1 "* ]]; }

# a StructureNet folder $3 of links to the shapes of folders $1 and $2, those of $2 with their ids prefixed by "f"
# (with their <cat>_geo point sets), and both folders' split lists joined
mix_folders() {
    for hier in "$2"/*_hier; do
        cat=$(basename "$hier" _hier)
        run mkdir -p "$3/${cat}_hier" "$3/${cat}_geo"
        [ -z "${DRY_RUN:-}" ] || continue
        for f in "$1/${cat}_hier"/*.json; do ln -sf "$(realpath "$f")" "$3/${cat}_hier/"; done
        for f in "$hier"/*.json; do ln -sf "$(realpath "$f")" "$3/${cat}_hier/f$(basename "$f")"; done
        for f in "$2/${cat}_geo"/*.npz; do ln -sf "$(realpath "$f")" "$3/${cat}_geo/f$(basename "$f")"; done
        for split in train test; do
            { cat "$1/${cat}_hier/$split.txt"; sed 's/^/f/' "$hier/$split.txt"; } > "$3/${cat}_hier/$split.txt"
        done
    done
}

# a StructureNet folder $3 of links to the real chairs of $1 (chair_hier, the chair segmenter's vocabulary) and to
# train shapes of the `structedit synth` folder $2 (ids s<kind><id>), added to the real chairs' train list: one to
# one, a seeded draw of as many as there are real train chairs where the folder has more (its 200 sources: 43,200)
mix_chairs() {
    run mkdir -p "$3/chair_hier"
    [ -z "${DRY_RUN:-}" ] || return 0
    for f in "$1/chair_hier"/*.json; do ln -sf "$(realpath "$f")" "$3/chair_hier/"; done
    cp "$1/chair_hier/taxonomy.txt" "$1/chair_hier/train.txt" "$1/chair_hier/test.txt" "$3/chair_hier/"
    python - "$2" "$3/chair_hier" <<'PY'
import sys
from pathlib import Path
from structedit.datasets import SynthDataset
data, out = Path(sys.argv[1]), Path(sys.argv[2])
import numpy as np
dataset, names = SynthDataset(data, "train"), []
shapes = [(kind, shape_id) for kind in dataset.kinds for shape_id in dataset.ids(kind)]
real = len((out / "train.txt").read_text().split())
if len(shapes) > real:
    shapes = [shapes[i] for i in sorted(np.random.default_rng(0).choice(len(shapes), real, replace=False))]
for kind, shape_id in shapes:
    link = out / f"s{kind}{shape_id}.json"
    link.unlink(missing_ok=True)
    link.symlink_to((data / kind / f"{shape_id}.json").resolve())
    names.append(link.stem)
with open(out / "train.txt", "a") as f:
    f.write("".join(f"{name}\n" for name in names))
PY
}

# a category of PartNet's ShapeAssembly programs imported in PartNet's vocabulary into $REAL_PARTNET
import_partnet() {
    if [ ! -f "$REAL_PARTNET/${1/storage/storagefurniture}_hier/train.txt" ]; then
        run structedit import-shapeassembly "$SHAPEASSEMBLY/$1" --category "$1" --out "$REAL_PARTNET" --quiet
    fi
}

run mkdir -p "$RUNS" "$SE" "$SEG" "$IMG"

if wants synth && [ ! -f "$DATA/index.json" ]; then
    run structedit synth --out "$DATA" --sources 200 --seed 0
fi

if wants structedit; then
    # StructEdit VAE: 2500 (stopped at 550) -> 1400 (stopped at 800) -> 2000 (at 1050) -> 2600 (at 1600) -> 3300 -> 16000
    R=$RUNS/structedit_vae
    run structedit train --data "$DATA" --model structedit --variant vae --neighborhood synthetic --out "$R" --steps 2500 --threads 1 --workers 1 --batch-size 32 --seed 0 --schedule cosine --checkpoint-every 50 --log-every 25 --stop-after 550
    run structedit train --out "$R" --resume --steps 1400 --threads 1 --workers 1 --checkpoint-every 50 --log-every 25 --stop-after 800
    run structedit train --out "$R" --resume --steps 2000 --threads 1 --workers 1 --checkpoint-every 50 --log-every 25 --stop-after 1050
    run structedit train --out "$R" --resume --steps 2600 --threads 1 --workers 1 --checkpoint-every 50 --log-every 25 --stop-after 1600
    run structedit train --out "$R" --resume --steps 3300 --threads 1 --workers 1 --checkpoint-every 50 --log-every 25
    run structedit train --data "$DATA" --out "$R" --resume --steps 16000 --threads 1 --workers 1 --checkpoint-every 250
    run structedit train --out "$R" --export "$SE/structedit_vae.pt"

    # StructEdit AE: 800 -> 5500 (stopped at 1250) -> 4500
    R=$RUNS/structedit_ae
    run structedit train --data "$DATA" --model structedit --variant ae --neighborhood synthetic --out "$R" --steps 800 --threads 1 --workers 1 --batch-size 32 --seed 0 --schedule cosine --checkpoint-every 25 --log-every 25
    run structedit train --data "$DATA" --out "$R" --resume --steps 5500 --threads 1 --workers 1 --checkpoint-every 250 --stop-after 1250
    run structedit train --data "$DATA" --out "$R" --resume --steps 4500 --threads 1 --workers 1 --checkpoint-every 250
    run structedit train --out "$R" --export "$SE/structedit_ae.pt"
fi

if wants structurenet; then
    # StructureNet AE: 1200 (stopped at 100) -> 500 (stopped at 300) -> 400 -> 4000
    R=$RUNS/structurenet_ae
    run structedit train --data "$DATA" --model structurenet --variant ae --out "$R" --steps 1200 --threads 1 --workers 1 --batch-size 32 --seed 0 --schedule cosine --checkpoint-every 100 --log-every 25 --stop-after 100
    run structedit train --out "$R" --resume --steps 500 --threads 1 --workers 1 --checkpoint-every 100 --log-every 25 --stop-after 300
    run structedit train --out "$R" --resume --steps 400 --threads 1 --workers 1 --checkpoint-every 100 --log-every 25
    run structedit train --data "$DATA" --out "$R" --resume --steps 4000 --threads 1 --workers 1 --checkpoint-every 250
    run structedit train --out "$R" --export "$SE/structurenet_ae.pt"

    # StructureNet VAE: 400 -> 6000
    R=$RUNS/structurenet_vae
    run structedit train --data "$DATA" --model structurenet --variant vae --out "$R" --steps 400 --threads 1 --workers 1 --batch-size 32 --seed 0 --schedule cosine --checkpoint-every 25 --log-every 25
    run structedit train --data "$DATA" --out "$R" --resume --steps 6000 --threads 1 --workers 1 --checkpoint-every 250
    run structedit train --out "$R" --export "$SE/structurenet_vae.pt"
fi

if wants segmenter; then
    # 1. the network from scratch: 15000 steps (the 115-minute budget never set the schedule)
    run python -m segmentation.train --data "$DATA" --out "$RUNS/seg_mid" --steps 15000 --minutes 115 --batch 6 --lr 2e-3 --seed 0 --threads 2 --checkpoint-every 250
    # 2. a warm restart to 30000 steps in a copy of that run (190 minutes, resumes included; ended at step 27,090)
    run cp -r "$RUNS/seg_mid" "$RUNS/seg_long"
    run python -m segmentation.train --data "$DATA" --out "$RUNS/seg_long" --steps 30000 --minutes 190 --batch 6 --lr 2e-3 --seed 0 --threads 2 --checkpoint-every 250 --resume
    run python -m segmentation.calibrate --data "$DATA" --model "$RUNS/seg_long/segmenter.pt" --out "$RUNS/seg_long_cal.pt"
    # 3. fine-tuned at twice every size (72 minutes; ended at step 6,135), calibrated on 300 clouds
    run python -m segmentation.train --data "$DATA" --out "$RUNS/seg_x2" --init "$RUNS/seg_long_cal.pt" --points 4096 --centres 1024 256 --k 32 32 --batch 6 --steps 9000 --minutes 72 --lr 5e-4 --seed 3 --threads 2 --part-balance 0.4
    run python -m segmentation.calibrate --data "$DATA" --model "$RUNS/seg_x2/segmenter.pt" --out "$RUNS/seg_x2_cal.pt" --clouds 300 --threads 2
    # 4. grown by the local geometry (95 minutes; ended at step 5,579), calibrated
    run python -m segmentation.train --data "$DATA" --out "$RUNS/seg_local" --init "$RUNS/seg_x2_cal.pt" --points 4096 --centres 1024 256 --k 32 32 --local-k 16 --batch 6 --steps 9000 --minutes 95 --lr 5e-4 --seed 4 --threads 2 --part-balance 0.4
    run python -m segmentation.calibrate --data "$DATA" --model "$RUNS/seg_local/segmenter.pt" --out "$RUNS/seg_local_cal.pt" --clouds 300 --threads 2
    # 5. fine-tuned on clouds without covered surface (95 minutes; ended at step 3,902), calibrated: the synthetic-world
    # chair segmenter (bundled until 2026-12-24; the real stage fine-tunes it on real chairs into the bundled file)
    run python -m segmentation.train --data "$DATA" --out "$RUNS/seg_cov" --init "$RUNS/seg_local_cal.pt" --points 4096 --centres 1024 256 --k 32 32 --local-k 16 --part-balance 0.4 --batch 6 --steps 9000 --minutes 95 --lr 3e-4 --seed 6 --threads 2
    run python -m segmentation.calibrate --data "$DATA" --model "$RUNS/seg_cov/segmenter.pt" --out "$RUNS/seg_synthetic.pt" --clouds 300 --threads 2
fi

if wants imaging; then
    # the encoder regresses the codes of the StructureNet AE rebuilt above: 2400 steps, then 2400 -> 2902 with the structure loss
    R=$RUNS/imaging
    run python -m imaging.train --data "$DATA" --out "$R" --structurenet "$SE/structurenet_ae.pt" --max-shapes 8000 --views 3 --image-size 96 --steps 2400 --batch-size 48 --lr 2e-3 --eval-every 200 --max-minutes 32 --seed 0 --threads 1 --no-progress
    run python -m imaging.train --data "$DATA" --out "$R" --structurenet "$SE/structurenet_ae.pt" --max-shapes 8000 --views 3 --image-size 96 --steps 3000 --batch-size 48 --lr 2e-3 --eval-every 100 --stop-after 2902 --structure-weight 0.05 --seed 0 --threads 1 --resume --no-progress --export "$IMG/image_encoder.pt"
fi

if wants real; then
    # real PartNet chairs (2806 train, 494 test; the segmenter's vocabulary), tables (4274, 758) and
    # storage furniture (1042, 179; PartNet's vocabulary); per category StructEdit on k-NN geo pairs
    # and both StructureNets, 2400 steps each
    if [ ! -f "$REAL/chair_hier/train.txt" ]; then
        run structedit import-shapeassembly "$SHAPEASSEMBLY/chair" --category chair --taxonomy synthetic --out "$REAL" --quiet
    fi
    for category in table storage; do import_partnet $category; done
    # the chair segmenter: the synthetic-world one fine-tuned on those real train chairs mixed one to one with the
    # synthetic train shapes, at half every size (62 minutes of time budget), calibrated at its full sizes, then warm
    # restarted once; then its recogniser, a one-class model of its global features on 900 training clouds
    mix_chairs "$REAL" "$DATA" "$RUNS/chair_mixed"
    run python -m segmentation.train --data "$RUNS/chair_mixed" --out "$RUNS/seg_realchair" --init "$RUNS/seg_synthetic.pt" --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.4 --batch-size 6 --steps 9000 --max-minutes 62 --lr 5e-4 --seed 7 --threads 2 --checkpoint-every 250
    run python -m segmentation.calibrate --data "$RUNS/chair_mixed" --segmenter "$RUNS/seg_realchair/segmenter.pt" --out "$RUNS/seg_realchair/calibrated.pt" --net-points 4096 --centres 1024 256 --k 32 32 --clouds 150 --threads 2
    # a warm restart on the same mixture, 9000 steps to the end of its schedule (55 minutes on the AVX-512 machine of
    # 2026-12-24 evening, 2.7 steps/s), calibrated at its full sizes again: the bundled chair segmenter
    run python -m segmentation.train --data "$RUNS/chair_mixed" --out "$RUNS/seg_realchair2" --init "$RUNS/seg_realchair/calibrated.pt" --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.4 --batch-size 6 --steps 9000 --max-minutes 75 --lr 3e-4 --seed 8 --threads 2 --checkpoint-every 250
    run python -m segmentation.calibrate --data "$RUNS/chair_mixed" --segmenter "$RUNS/seg_realchair2/segmenter.pt" --out "$SEG/segmenter.pt" --net-points 4096 --centres 1024 256 --k 32 32 --clouds 150 --threads 2
    run python -m segmentation.recogniser --data "$RUNS/chair_mixed" --segmenter "$SEG/segmenter.pt" --out "$SEG/recogniser.pt" --clouds 900 --threads 2
    for category in chair table storage; do
        folder=$REAL_PARTNET/${category/storage/storagefurniture}_hier
        if [ $category = chair ]; then folder=$REAL/chair_hier; fi
        R=$RUNS/real_${category}_structedit_vae
        # chairs: the box-delta loss weighted 100 and the structure terms 3x (chosen on a validation split, RESULTS.md);
        # tables and storage: the paper's weights
        weights=(); if [ $category = chair ]; then weights=(--loss-weights diff_box=100 type=3 exists=3 leaf=3 semantic=0.3); fi
        run structedit train --data "$folder" --model structedit --variant vae --neighborhood geo --k 100 --neighbor-points 256 --out "$R" --steps 2400 --threads 1 --seed 0 "${weights[@]}"
        run structedit train --out "$R" --export "$SE/real_${category}_structedit_vae.pt"
        for variant in ae vae; do
            R=$RUNS/real_${category}_structurenet_$variant
            run structedit train --data "$folder" --model structurenet --variant $variant --out "$R" --steps 2400 --threads 1 --seed 0
            run structedit train --out "$R" --export "$SE/real_${category}_structurenet_$variant.pt"
        done
    done
    # the table image encoder: renders of 3000 real train tables into real_table_structurenet_ae's latent space
    run python -m imaging.train --data "$REAL_PARTNET/table_hier" --out "$RUNS/img_table" --structurenet "$SE/real_table_structurenet_ae.pt" --max-shapes 3000 --views 3 --image-size 96 --steps 5000 --batch-size 48 --lr 2e-3 --eval-every 250 --max-minutes 40 --seed 0 --threads 1 --quiet --export "$IMG/table_image_encoder.pt"
    # the storage image encoder: 6 renders of each real train storage structure (1,042) into real_storage_structurenet_ae's
    run python -m imaging.train --data "$REAL_PARTNET/storagefurniture_hier" --out "$RUNS/img_storage" --structurenet "$SE/real_storage_structurenet_ae.pt" --max-shapes 3000 --views 6 --image-size 96 --steps 5000 --batch-size 48 --lr 2e-3 --eval-every 250 --max-minutes 50 --seed 0 --threads 1 --quiet --export "$IMG/storage_image_encoder.pt"
    # the chair image encoder: renders of the real train chairs (the chair segmenter's vocabulary) into real_chair_structurenet_ae's
    run python -m imaging.train --data "$REAL/chair_hier" --out "$RUNS/img_chair" --structurenet "$SE/real_chair_structurenet_ae.pt" --max-shapes 3000 --views 3 --image-size 96 --steps 5000 --batch-size 48 --lr 2e-3 --eval-every 250 --max-minutes 50 --seed 0 --threads 1 --quiet --export "$IMG/chair_image_encoder.pt"
fi

if wants furniture; then
    # the furniture segmenter (chairs, tables, storage in PartNet's vocabulary) on the real structures of all
    # three categories, from the chair segmenter's weights (a fresh last semantic layer), calibrated, and its recogniser;
    # the bundled run was resumed at steps 400 and 600 (a chair of 28 leaves stopped it once; --threads 2 -> 1;
    # --minutes 85 -> 115 -> 95)
    for category in chair table storage; do import_partnet $category; done
    run python -m segmentation.train --data "$REAL_PARTNET" --out "$RUNS/furniture_seg" --init "$RUNS/seg_synthetic.pt" --steps 8000 --minutes 95 --batch 6 --lr 1e-3 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.3 --seed 0 --threads 1
    run python -m segmentation.calibrate --data "$REAL_PARTNET" --model "$RUNS/furniture_seg/segmenter.pt" --out "$RUNS/furniture_seg/calibrated.pt" --clouds 30 --points 2048
    # then 95 more minutes on those structures mixed with 850 furniture-world meshes per category (clouds from their
    # part points where a shape has them: --points-from auto), calibrated, and the recogniser fitted to it
    FURNITURE=${FURNITURE:-data/furniture_train}
    if [ ! -f "$FURNITURE/chair_hier/train.txt" ]; then
        run structedit synth --family furniture --out "$FURNITURE" --sources 1000 --seed 2
    fi
    mix_folders "$REAL_PARTNET" "$FURNITURE" "$RUNS/furniture_mixed"
    run python -m segmentation.train --data "$RUNS/furniture_mixed" --points-from auto --out "$RUNS/furniture_seg2" --init "$RUNS/furniture_seg/calibrated.pt" --steps 8000 --minutes 95 --batch 6 --lr 5e-4 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.3 --seed 1 --threads 1
    run python -m segmentation.calibrate --data "$RUNS/furniture_mixed" --model "$RUNS/furniture_seg2/segmenter.pt" --out "$RUNS/furniture_seg2/calibrated.pt" --clouds 60 --points 2048
    # a warm restart on the same data (2026-12-18, session 19: 85 minutes, ended at step 3,821)
    run python -m segmentation.train --data "$RUNS/furniture_mixed" --points-from auto --out "$RUNS/furniture_seg3" --init "$RUNS/furniture_seg2/calibrated.pt" --steps 8000 --minutes 85 --batch 6 --lr 4e-4 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.3 --seed 2 --threads 1 --checkpoint-every 250
    run python -m segmentation.calibrate --data "$RUNS/furniture_mixed" --model "$RUNS/furniture_seg3/segmenter.pt" --out "$RUNS/furniture_seg3/calibrated.pt" --clouds 60 --points 2048
    # a second warm restart (2026-12-23, session 24: 100 minutes, ended at step 4,288 on the time budget)
    run python -m segmentation.train --data "$RUNS/furniture_mixed" --points-from auto --out "$RUNS/furniture_seg4" --init "$RUNS/furniture_seg3/calibrated.pt" --steps 8000 --minutes 100 --batch 6 --lr 3e-4 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.3 --seed 3 --threads 1 --checkpoint-every 250
    run python -m segmentation.calibrate --data "$RUNS/furniture_mixed" --model "$RUNS/furniture_seg4/segmenter.pt" --out "$RUNS/furniture_seg4/calibrated.pt" --clouds 60 --points 2048
    # the front model of cabinets (which long side faces the front: a logistic regression on depth features, no network)
    # a third warm restart (2026-12-24 night; its furniture world has stools, 128 of 1,000 chairs: the bundled weights;
    # that FW was made at commit 5c309f6, before the bar stools of 1aee67a, which a FW made now has: the upright model
    # below was fitted on one with them; a fourth warm restart on it is kept out of the package, checkpoints/README.md)
    run python -m segmentation.train --data "$RUNS/furniture_mixed" --points-from auto --out "$RUNS/furniture_seg5" --init "$RUNS/furniture_seg4/calibrated.pt" --steps 10000 --minutes 65 --batch 6 --lr 3e-4 --points 2048 --centres 512 128 --k 16 16 --local-k 16 --part-balance 0.3 --seed 4 --threads 2 --checkpoint-every 250
    run python -m segmentation.calibrate --data "$RUNS/furniture_mixed" --model "$RUNS/furniture_seg5/segmenter.pt" --out "$RUNS/furniture_seg5/calibrated.pt" --clouds 60 --points 2048 --threads 2
    run python -m segmentation.front --data "$RUNS/furniture_mixed" --segmenter "$RUNS/furniture_seg5/calibrated.pt" --out "$SEG/furniture_segmenter.pt" --categories storage_furniture --clouds 2000 --seed 0
    run python -m segmentation.recogniser --data "$RUNS/furniture_mixed" --segmenter "$SEG/furniture_segmenter.pt" --out "$SEG/furniture_recogniser.pt" --clouds 900 --threads 2
    # the upright model of --up auto (a logistic regression on height features and what the segmenter makes of
    # each candidate; a prior of 2/3 of files y or z up), fitted on the real and furniture-world shapes and on the
    # synthetic chairs, sofas and stools of a small `structedit synth` folder
    SYNTH_SMALL=${SYNTH_SMALL:-data/synth_small}
    if [ ! -f "$SYNTH_SMALL/index.json" ]; then
        run structedit synth --out "$SYNTH_SMALL" --sources 12 --seed 0
    fi
    run python -m segmentation.upright --data "$REAL_PARTNET" "$FURNITURE" "$SYNTH_SMALL" --segmenter "$SEG/furniture_segmenter.pt" --out "$SEG/upright.pt" --clouds 300 --threads 2
fi
