"""Shipped parameter files (package data): vehicles, aero sets, driver profiles, campaigns,
sessions."""
