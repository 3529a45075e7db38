//! End-to-end tests: the real `kestrel` server and workers as processes on loopback.

mod auth;
mod cli;
mod connections;
mod dashboard;
mod demo;
mod faults;
mod flooding;
mod harness;
mod hostile;
mod interchange;
mod learned;
mod limits;
mod mission_report;
mod missions;
mod observability;
mod protocol;
mod relocated;
mod replicas;
mod resilience;
mod screener;
mod tenants;
mod tls;
mod training;
mod trust;
