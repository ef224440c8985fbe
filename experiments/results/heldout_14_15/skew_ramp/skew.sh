J=/work/main/.venv/bin/jaxvo; PY=/work/main/.venv/bin/python
for PS in fog_14 fog_15 photo_14 dusk_15 dusk_14 photo_15 fog_09 fog_10 dusk_10 photo_13; do P=${PS%_*}; S=${PS#*_}
  D=~/.cache/jaxvo/synth/town_$P-seed0-64x192-n600-r1
  $PY /tmp/exp/skewfix.py $PS
  echo "$PS $($PY /work/main/experiments/refine_offline.py /tmp/exp/skew/$PS $D/sequences/$S $D/poses/$S.txt 2>&1 | tail -1)"
done; echo ALLDONE
