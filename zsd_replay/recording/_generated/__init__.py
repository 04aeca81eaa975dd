"""Code generated from schemas/zsd/*.proto by scripts/gen_protos.py; do not edit."""
