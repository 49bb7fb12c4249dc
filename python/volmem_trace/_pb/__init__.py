"""Protobuf modules generated from formats/*.proto by python/generate_pb.py (do not edit)."""
