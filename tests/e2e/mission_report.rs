//! The mission report: `GET /missions/{id}/report` as JSON and HTML after a mission flew, checked
//! against the mission's spec and metrics, and `kestrel mission report` writing it with every
//! fine view re-rendered.

use std::time::Duration;

use kestrel_core::Preset;

use crate::harness::*;

#[tokio::test(flavor = "multi_thread")]
async fn the_mission_report_accounts_for_every_planted_defect_and_fine_view() {
    let dir = temp_dir("mission-report");
    let server = Server::start(&dir, 3000);
    let _w = Worker::start(&server, 4, "w1");
    let rest = server.rest();
    let m = submit(&rest, "small", 21, true).await;
    let done = wait_for(&rest, &m.id, Duration::from_secs(120), |m| m.status.is_terminal()).await;
    assert_eq!(done.status, kestrel_client::MissionStatus::Completed, "{:?}", done.error);
    let spec = Preset::Small.generate(21);
    let metrics: kestrel_core::metrics::EpisodeMetrics = serde_json::from_value(done.metrics.clone()).unwrap();

    let report = rest.get_json(&format!("/missions/{}/report", m.id)).await.unwrap();
    assert_eq!(report["mission"]["id"], m.id.as_str());
    let metric = |name: &str| {
        report["metrics"].as_array().unwrap().iter().find(|x| x["name"] == name).map(|x| x["value"].clone())
    };
    assert_eq!(metric("completion_time").and_then(|v| v.as_f64()), Some(metrics.completion_time));
    // Every planted defect is either flagged or listed as missed, and each class's count is the spec's.
    let planted: usize = spec.task_points.iter().map(|t| t.defects.len()).sum();
    let flagged = report["flagged"].as_array().unwrap();
    let true_flags = flagged.iter().filter(|f| !f["planted"].is_null()).count();
    assert_eq!(true_flags + report["missed"].as_array().unwrap().len(), planted, "{report}");
    let false_alarms = flagged.iter().filter(|f| f["planted"].is_null()).count();
    assert_eq!(false_alarms as u32, metrics.false_alarms, "{report}");
    for (k, class) in kestrel_core::defect::DefectClass::ALL.iter().enumerate() {
        let row = report["accuracy"].as_array().unwrap().iter().find(|a| a["class"] == class.name()).unwrap();
        let want = spec.task_points.iter().flat_map(|t| &t.defects).filter(|d| d.class == *class).count();
        assert_eq!(row["planted"].as_u64(), Some(want as u64), "{row}");
        assert_eq!(row["accuracy"].as_f64(), metrics.detection_accuracy[k], "{row}");
    }
    // A done fine task has its views, each from a UAV of the fleet, good enough and in front.
    let mut views = 0;
    for f in flagged.iter().filter(|f| f["fine_status"] == "done") {
        let v = f["views"].as_array().unwrap();
        assert!(v.len() as u32 >= spec.fine.views_required, "{f}");
        for view in v {
            assert!(view["uav"].as_u64().unwrap() < spec.uavs.len() as u64, "{view}");
            assert!(view["quality"].as_f64().unwrap() >= spec.fine.quality_threshold, "{view}");
            assert!((0.0..=90.0).contains(&view["incidence_deg"].as_f64().unwrap()), "{view}");
        }
        views += v.len();
    }
    assert!(views > 0, "no fine view in the report: {report}");

    // HTML, by format or by Accept; a bad format is refused by name.
    let http = server.http_client(reqwest::Client::builder());
    let url = format!("{}/missions/{}/report", server.http, m.id);
    let page = http.get(format!("{url}?format=html")).send().await.unwrap();
    assert_eq!(page.status(), 200);
    assert!(page.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let text = page.text().await.unwrap();
    assert!(
        text.contains("Mission report") && text.contains("Accuracy per category") && !text.contains("<script"),
        "{text}"
    );
    let page = http.get(&url).header("accept", "text/html").send().await.unwrap();
    assert!(page.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let bad = http.get(format!("{url}?format=xml")).send().await.unwrap();
    assert_eq!(bad.status(), 400);
    assert!(bad.text().await.unwrap().contains("format"));

    // Every flagged element's pictures, from the image route: a PNG 256 wide with its caption
    // beneath, inside the stated bound; the best fine view where it has one, else a 404 that
    // says so; the coarse image always (each was flagged from a screening).
    let image = |task: &serde_json::Value, element: &serde_json::Value, view: &str| {
        format!("{}/missions/{}/elements/{task}/{element}/image?view={view}", server.http, m.id)
    };
    let png_dir = dir.join("served");
    std::fs::create_dir_all(&png_dir).unwrap();
    let mut served = 0;
    for f in flagged {
        for view in ["best", "coarse"] {
            let r = http.get(image(&f["task"], &f["element"], view)).send().await.unwrap();
            if view == "best" && f["views"].as_array().unwrap().is_empty() {
                assert_eq!(r.status(), 404, "{f}");
                assert!(r.text().await.unwrap().contains("no accepted fine view"));
                continue;
            }
            assert_eq!(r.status(), 200, "{view} of {f}");
            assert_eq!(r.headers()["content-type"], "image/png");
            assert_eq!(r.headers()["x-kestrel-screener"], "surrogate", "U0 runs the surrogate here");
            let bytes = r.bytes().await.unwrap();
            assert!(bytes.len() > 1024 && bytes.len() <= kestrel_screener::evidence::MAX_PNG_BYTES, "{}", bytes.len());
            let path = png_dir.join(format!("{}-{}-{view}.png", f["task"], f["element"]));
            std::fs::write(&path, &bytes).unwrap();
            let (w, h, _) = kestrel_screener::dataset::read_png(&path).unwrap();
            assert!(w == 256 && h > 256 && h <= 256 + 64, "{w}x{h}");
            served += 1;
        }
    }
    assert!(served > flagged.len(), "a coarse image of each and some fine ones: {served}");
    let (t, e) = (&flagged[0]["task"], &flagged[0]["element"]);
    // The same picture twice: drawn, not sampled.
    let a = http.get(image(t, e, "coarse")).send().await.unwrap().bytes().await.unwrap();
    let b = http.get(image(t, e, "coarse")).send().await.unwrap().bytes().await.unwrap();
    assert_eq!(a, b);
    // Bad requests name what is wrong; no token, no picture.
    let r = http.get(image(t, e, "sideways")).send().await.unwrap();
    assert_eq!(r.status(), 400);
    assert!(r.text().await.unwrap().contains("view"));
    let r = http.get(image(&serde_json::json!(99), e, "coarse")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    assert!(r.text().await.unwrap().contains("task 99"));
    let r = http.get(image(t, &serde_json::json!(100000), "coarse")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    assert!(r.text().await.unwrap().contains("element 100000"));
    let r = http.get(image(t, &serde_json::json!("x"), "coarse")).send().await.unwrap();
    assert_eq!(r.status(), 400);
    let r = reqwest::Client::new().get(image(t, e, "coarse")).send().await.unwrap();
    assert_eq!(r.status(), 401);
    let viewer =
        reqwest::Client::new().get(image(t, e, "coarse")).bearer_auth(&server.tokens.viewer).send().await.unwrap();
    assert_eq!(viewer.status(), 200, "a viewer token reads pictures");

    // The CLI writes the document a person hands over: the HTML with every picture inlined (a
    // coarse image per flagged element and every fine view), its PDF, and the CSV beside them.
    let out = dir.join("report");
    let o = kestrel()
        .args(["mission", "report", &m.id, "--http", &server.http, "--out"])
        .arg(&out)
        .env("KESTREL_TOKEN", &server.tokens.viewer)
        .output()
        .unwrap();
    let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{said}");
    let all_views: usize = flagged.iter().map(|f| f["views"].as_array().unwrap().len()).sum();
    let pictures = flagged.len() + all_views;
    let images: Vec<_> = std::fs::read_dir(out.join("images")).unwrap().flatten().collect();
    assert_eq!(images.len(), pictures, "{said}");
    for i in &images {
        assert_eq!(&std::fs::read(i.path()).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<img src=\"data:image/jpeg;base64,").count(), pictures);
    assert!(!html.contains("src=\"http") && !html.contains("<script"), "self-contained, no script");
    assert!(html.contains("Site map") && html.contains("never flagged"), "{said}");
    assert_eq!(&std::fs::read(out.join("report.pdf")).unwrap()[..5], b"%PDF-", "{said}");
    assert!(std::fs::read_to_string(out.join("mission.csv")).unwrap().starts_with("kind,"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json, report);

    // Looked at as a person would: the HTML in Chromium loads every picture and fetches nothing
    // beyond the file; the PDF's pages hold every picture and say what the HTML says.
    let look = |what: &str, file: &str| {
        let o = std::process::Command::new(venv().join("bin/python"))
            .arg(repo().join("tests/python/report_check.py"))
            .arg(what)
            .arg(out.join(file))
            .arg(out.join("looked"))
            .output()
            .unwrap();
        let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "report_check {what}: {said}");
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let seen = look("html", "report.html");
    assert_eq!(seen["images"].as_u64(), Some(pictures as u64), "{seen}");
    assert_eq!(seen["loaded"].as_u64(), Some(pictures as u64), "{seen}");
    assert_eq!(seen["widths"], serde_json::json!([256]), "{seen}");
    assert_eq!(seen["defects"].as_u64(), Some(flagged.len() as u64), "{seen}");
    assert_eq!(seen["map_svg"].as_u64(), Some(1), "{seen}");
    assert_eq!(seen["outside_requests"], serde_json::json!([]), "{seen}");
    assert_eq!(seen["errors"], serde_json::json!([]), "{seen}");
    assert!(out.join("looked/report.png").is_file());
    let pdf = look("pdf", "report.pdf");
    assert_eq!(pdf["images"].as_u64(), Some(pictures as u64), "{}", pdf["pages"]);
    let pages = pdf["pages"].as_u64().unwrap();
    assert!(pages >= 2, "{pages} pages");
    assert!(out.join(format!("looked/page-{pages}.png")).is_file());
    let text = pdf["text"].as_str().unwrap();
    assert!(
        text.contains("Mission report") && text.contains("Suspected defects") && text.contains("Metrics"),
        "{text}"
    );
}
