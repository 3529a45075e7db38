//! Multi-row writes shared by a mission's creation and its steps' commits, in batches under each
//! engine's bound-parameter limit, and how the rows spell the model's kinds.

/// Stable name of an element class.
pub(super) fn class_name(c: kestrel_core::screening::ElementClass) -> &'static str {
    match c {
        kestrel_core::screening::ElementClass::Key => "key",
        kestrel_core::screening::ElementClass::Normal => "normal",
        kestrel_core::screening::ElementClass::Uninspected => "uninspected",
    }
}

/// Stable name of an assignment kind.
pub(super) fn assignment_name(k: kestrel_core::observation::AssignmentKind) -> &'static str {
    match k {
        kestrel_core::observation::AssignmentKind::Idle => "idle",
        kestrel_core::observation::AssignmentKind::Coarse => "survey",
        kestrel_core::observation::AssignmentKind::Fine => "fine",
    }
}

/// Rows per multi-row INSERT: 11 parameters a row, under the 32,766 bound parameters SQLite allows
/// since 3.32 (the bundled library is newer) and PostgreSQL's 65,535.
pub(super) const ROWS_PER_INSERT: usize = 2_900;

/// Inserts (step, uav, detection) rows of any number of images into transaction `$tx`, each
/// image at most once (the `images` table says which are stored), up to [`ROWS_PER_INSERT`] rows
/// a statement: the fewer round trips, the closer to the engine's own speed. Evaluates to the
/// rows inserted.
macro_rules! insert_detections_flat {
    ($tx:ident, $d:ident, $db:ty, $mission:expr, $rows:expr) => {{
        let rows: &[(u32, u32, &DetectionRow)] = $rows;
        let mut inserted: u64 = 0;
        if !rows.is_empty() {
            let seq: i64 =
                sqlx::query($d.sql("SELECT seq FROM missions WHERE id = ?")).bind($mission).fetch_one(&mut *$tx).await?.get(0);
            // Which images are new: claim each (step, uav) once, in one statement; RETURNING lists
            // the rows actually inserted (those not stored before).
            let images: std::collections::BTreeSet<(u32, u32)> = rows.iter().map(|(s, u, _)| (*s, *u)).collect();
            let images: Vec<(u32, u32)> = images.into_iter().collect();
            let mut new_images = std::collections::BTreeSet::new();
            for chunk in images.chunks(10_000) {
                let mut qb = sqlx::QueryBuilder::<$db>::new("INSERT INTO images (mission, step, uav) ");
                qb.push_values(chunk, |mut b, (step, uav)| {
                    b.push_bind(seq).push_bind(i64::from(*step)).push_bind(i64::from(*uav));
                });
                qb.push(" ON CONFLICT DO NOTHING RETURNING step, uav");
                // Its text changes with the number of images: not kept in the statement cache.
                for row in qb.build().persistent(false).fetch_all(&mut *$tx).await? {
                    new_images.insert((row.get::<i64, _>(0) as u32, row.get::<i64, _>(1) as u32));
                }
            }
            let fresh: Vec<&(u32, u32, &DetectionRow)> =
                rows.iter().filter(|(s, u, _)| new_images.contains(&(*s, *u))).collect();
            for chunk in fresh.chunks($crate::store::bulk::ROWS_PER_INSERT) {
                let mut qb = sqlx::QueryBuilder::<$db>::new(
                    "INSERT INTO detections (mission, step, uav, task, element, quality, crack, corrosion, loosening, deformation, c_coarse) ",
                );
                qb.push_values(chunk, |mut b, (step, uav, row)| {
                    b.push_bind(seq)
                        .push_bind(i64::from(*step))
                        .push_bind(i64::from(*uav))
                        .push_bind(i64::from(row.task))
                        .push_bind(i64::from(row.element))
                        .push_bind(row.quality)
                        .push_bind(row.scores[0])
                        .push_bind(row.scores[1])
                        .push_bind(row.scores[2])
                        .push_bind(row.scores[3])
                        .push_bind(row.c_coarse());
                });
                // Full chunks share one text and one cached statement; the last chunk's text is new
                // almost every step, and cached, each such statement (tens of thousands of
                // parameters) would hold memory until sqlx's cache of 100 a connection evicted it.
                let full = chunk.len() == $crate::store::bulk::ROWS_PER_INSERT;
                inserted += qb.build().persistent(full).execute(&mut *$tx).await?.rows_affected();
            }
        }
        inserted
    }};
}

/// Fine tasks a statement of [`upsert_fine_tasks`] (11 parameters a row, under SQLite's 32,766).
pub(super) const FINE_TASKS_PER_UPSERT: usize = 2_900;

/// Upserts fine tasks into transaction `$tx`, many a statement: a mission's last commit can
/// carry thousands, and one statement each cost more than its 3 MB snapshot.
macro_rules! upsert_fine_tasks {
    ($tx:ident, $db:ty, $mission:expr, $fine:expr) => {{
        let fine: &[FineTaskReport] = $fine;
        for chunk in fine.chunks($crate::store::bulk::FINE_TASKS_PER_UPSERT) {
            let mut qb = sqlx::QueryBuilder::<$db>::new(
                "INSERT INTO fine_tasks (mission_id, id, task, element, priority, status, deadline, views_done, cooperators, views_json, offered_by) ",
            );
            qb.push_values(chunk, |mut b, f| {
                let coop = serde_json::to_string(&f.cooperators).unwrap_or_else(|_| "[]".into());
                let views = serde_json::to_string(&f.views).unwrap_or_else(|_| "[]".into());
                b.push_bind($mission)
                    .push_bind(i64::from(f.id))
                    .push_bind(i64::from(f.task))
                    .push_bind(i64::from(f.element))
                    .push_bind(f.priority)
                    .push_bind(f.status.name())
                    .push_bind(i64::from(f.deadline))
                    .push_bind(i64::from(f.views_done))
                    .push_bind(coop)
                    .push_bind(views)
                    .push_bind(f.offered_by.map(i64::from));
            });
            qb.push(
                " ON CONFLICT (mission_id, id) DO UPDATE SET task = excluded.task, element = excluded.element,
                   priority = excluded.priority, status = excluded.status, deadline = excluded.deadline,
                   views_done = excluded.views_done, cooperators = excluded.cooperators, views_json = excluded.views_json,
                   offered_by = excluded.offered_by",
            );
            // Its text changes with the number of tasks: not kept in the statement cache.
            qb.build().persistent(chunk.len() == $crate::store::bulk::FINE_TASKS_PER_UPSERT).execute(&mut *$tx).await?;
        }
    }};
}

/// Elements a statement of [`upsert_elements`] (9 parameters a row, under SQLite's 32,766).
pub(super) const ELEMENTS_PER_UPSERT: usize = 3_600;

/// Upserts elements into transaction `$tx`, many a statement (9 parameters a row).
macro_rules! upsert_elements {
    ($tx:ident, $db:ty, $mission:expr, $elements:expr) => {{
        let elements: &[ElementReport] = $elements;
        for chunk in elements.chunks($crate::store::bulk::ELEMENTS_PER_UPSERT) {
            let mut qb = sqlx::QueryBuilder::<$db>::new(
                "INSERT INTO elements (mission_id, task, element, class, weight, captured, c_coarse, q_final, suspected) ",
            );
            qb.push_values(chunk, |mut b, e| {
                b.push_bind($mission)
                    .push_bind(i64::from(e.task))
                    .push_bind(i64::from(e.element))
                    .push_bind($crate::store::bulk::class_name(e.class))
                    .push_bind(e.weight)
                    .push_bind(e.captured)
                    .push_bind(e.c_coarse)
                    .push_bind(e.q_final)
                    .push_bind(e.suspected);
            });
            qb.push(
                " ON CONFLICT (mission_id, task, element) DO UPDATE SET weight = excluded.weight, captured = excluded.captured,
                   c_coarse = excluded.c_coarse, q_final = excluded.q_final, suspected = excluded.suspected",
            );
            qb.build().persistent(chunk.len() == $crate::store::bulk::ELEMENTS_PER_UPSERT).execute(&mut *$tx).await?;
        }
    }};
}

/// Upserts UAV `$i` of a mission, with the worker holding its lease, into transaction `$tx`.
macro_rules! upsert_uav {
    ($tx:ident, $d:ident, $mission:expr, $i:expr, $u:expr, $worker:expr) => {{
        let u: &UavReport = $u;
        sqlx::query($d.sql(
            "INSERT INTO uavs (mission_id, uav, x, y, z, energy, assignment, worker_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?)
             ON CONFLICT (mission_id, uav) DO UPDATE SET x = excluded.x, y = excluded.y, z = excluded.z,
               energy = excluded.energy, assignment = excluded.assignment, worker_id = excluded.worker_id",
        ))
        .bind($mission)
        .bind($i as i64)
        .bind(u.position.x)
        .bind(u.position.y)
        .bind(u.position.z)
        .bind(u.energy)
        .bind($crate::store::bulk::assignment_name(u.assignment))
        .bind($worker)
        .execute(&mut *$tx)
        .await?;
    }};
}
