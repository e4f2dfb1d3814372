from django.urls import path

from reports import api

urlpatterns = [
    path("certificates/", api.CertificateList.as_view(), name="api-certificates"),
    path("certificates/<str:number>/", api.CertificateDetail.as_view(), name="api-certificate"),
    path("certificates/<str:number>/pdf", api.CertificatePdf.as_view(), name="api-certificate-pdf"),
    path("certificates/<str:number>/dcc", api.CertificateDcc.as_view(), name="api-certificate-dcc"),
    path("certificates/<str:number>/amendments/", api.Amendments.as_view(), name="api-amendments"),
    path("certificates/<str:number>/camera-model", api.CertificateCameraModel.as_view(),
         name="api-certificate-camera-model"),
    path("calibrations/<int:pk>/submit/", api.Submit.as_view(), name="api-submit"),
    path("calibrations/<int:pk>/review/", api.Review.as_view(), name="api-review"),
    path("calibrations/<int:pk>/issue/", api.Issue.as_view(), name="api-issue"),
    path("calibrations/<int:pk>/model-check-decision/", api.ModelCheckDecisionView.as_view(),
         name="api-model-check-decision"),
]
