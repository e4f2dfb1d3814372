from django.urls import path

from reports import views

app_name = "reports"

urlpatterns = [
    path("calibrations/<int:pk>/submit/", views.calibration_submit, name="submit"),
    path("calibrations/<int:pk>/review/", views.calibration_review, name="review"),
    path("calibrations/<int:pk>/issue/", views.calibration_issue, name="issue"),
    path("calibrations/<int:pk>/model-check/", views.model_check_decision, name="model-check"),
    path("calibrations/<int:pk>/model-check/ask/", views.model_check_request, name="model-check-request"),
    path("calibrations/<int:pk>/preview.pdf", views.calibration_preview, name="preview"),
    path("certificates/<str:number>/pdf/", views.certificate_pdf, name="pdf"),
    path("certificates/<str:number>/camera-model/", views.certificate_camera_model, name="camera-model"),
    path("certificates/<str:number>/amend/", views.certificate_amend, name="amend"),
    path("certificates/<str:number>/revise/", views.amendment_open, name="revise"),
    path("certificates/<str:number>/reverify/", views.certificate_reverify, name="reverify"),
    path("customers/<int:pk>/invite/", views.customer_invite, name="invite"),
    path("portal/", views.portal, name="portal"),
    path("portal/cameras/<int:pk>/", views.portal_camera, name="portal-camera"),
    path("portal/certificates/<str:number>/pdf/", views.portal_certificate_pdf, name="portal-pdf"),
    path("portal/certificates/<str:number>/camera-model/", views.portal_camera_model, name="portal-camera-model"),
    path("dcc/reftypes/", views.dcc_reftypes, name="dcc-reftypes"),
    path("verify/", views.verify_number, name="verify-number"),
    path("verify/<str:number>/", views.verify, name="verify"),
]
